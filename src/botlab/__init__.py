"""botlab: motion control and odometry for MBot-class differential-drive robots.

The control core is C (``core/``), run here through the private extension
``botlab._core``; the same code runs against the simulator (``botlab.sim``).
"""

__all__ = ["__version__"]


def __getattr__(name: str):
    # looked up on first use: importlib.metadata costs a fifth of the CLI's
    # start-up, and parsing a command line never needs the version
    if name != "__version__":
        raise AttributeError(f"module 'botlab' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    global __version__
    try:
        __version__ = version("botlab")
    except PackageNotFoundError:  # running from a source tree without install
        __version__ = "0.0.0+unknown"
    return __version__
