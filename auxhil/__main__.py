import sys

from auxhil.cli import main

sys.exit(main())
