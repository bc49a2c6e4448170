"""The MBot link: botlab speaking the MBot's own serial protocol and LCM messages.

- ``frame``: the board's serial frames and packed payloads (the C core's ``mbot_serial``).
- ``lcmtypes``: the ``mbot_lcm_msgs`` types, generated at build time by ``lcm-gen``.
- ``transport``: messages on the board's serial port or an LCM bus, one interface.
- ``wheels``: the link's wheel conventions (index, sense) against botlab's.
- ``board``: the simulator as an MBot control board (``Board``).
- ``serve``: that board served on an LCM bus (``serve(lc, robot, seed)``, the
  module is callable) or a pseudo-terminal (``serve.serve_serial(path, ...)``);
  ``botlab serve`` on the command line.  Imported on first use, so importing
  ``botlab.mbot`` stays light.
"""


def __getattr__(name: str):
    # `serve` is a submodule; importing it sets the package attribute to the
    # module (callable as serve.serve), whichever import comes first.
    if name == "serve":
        import importlib

        return importlib.import_module("botlab.mbot.serve")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
