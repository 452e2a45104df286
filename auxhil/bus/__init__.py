"""The bus layer: mapping, DBC codec, recorder (python-can + cantools)."""
