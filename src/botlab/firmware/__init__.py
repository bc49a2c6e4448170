"""The board image's tooling on the host: its UF2 file (``uf2``), and the
emulator that runs it (docs/firmware.md)."""
