"""The package version (one place; read by the API and the CLI)."""

__version__ = "0.2.0"
