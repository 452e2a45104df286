"""pytest plugin and fixtures for virtual-bus integration tests (see README)."""
