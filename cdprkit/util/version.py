"""The installed cdprkit version (written into bundles and logs)."""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("cdprkit")
except PackageNotFoundError:  # running from a checkout that was never installed
    __version__ = "0+unknown"
