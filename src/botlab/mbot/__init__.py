"""The MBot link: botlab speaking the MBot's own serial protocol and LCM messages.

- ``frame``: the board's serial frames and packed payloads (the C core's ``mbot_serial``).
- ``lcmtypes``: the ``mbot_lcm_msgs`` types, generated at build time by ``lcm-gen``.
"""
