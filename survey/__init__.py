"""gear-survey: task-graph surveys of planetary-gear vibration under tooth profile
modification (Bahk & Parker 2013)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("gear-survey")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"
