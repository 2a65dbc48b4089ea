"""The package version, in one place (imported by manifests, dataset.json and --version)."""

__version__ = "0.1.0"
