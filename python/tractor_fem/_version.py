"""The package version, read from the installed distribution's metadata (set from Cargo.toml by maturin)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__: str = version("tractor_fem")
except PackageNotFoundError:  # a source tree on sys.path that was never installed
    __version__ = "0+unknown"
