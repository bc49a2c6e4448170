"""See a run in Foxglove: an MCAP file (``--mcap FILE``) and a live view (``--live [PORT]``).

    channels.py  what goes on which topic, in Foxglove's own schemas (and botlab's for the plots)
    recorder.py  ViewSession: the sinks of one command, its timeline, and the robot wrapper
    live.py      the Foxglove WebSocket server and the wall-clock pacing
    layout.py    the Foxglove layout shipped in foxglove/botlab-layout.json
    lcmlog.py    a real MBot's lcm-logger file on the same channels

docs/foxglove.md shows how to open a run.  Importing this package imports
nothing heavy; its modules import the foxglove SDK, which the CLI loads only
when a view was asked for.
"""

# The live server's defaults, here so that the CLI can state them without
# importing the SDK: port 8765 (Foxglove's usual), loopback only.
DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
#: The WebSocket subprotocol foxglove-sdk 0.30's server speaks (the Foxglove
#: app offers it; the older ``foxglove.websocket.v1`` alone is refused).
SUBPROTOCOL = "foxglove.sdk.v1"
