"""What the step experiment offers its callers (the CLI's choices and bounds):
plain data, so the command line can list it without loading the experiment."""

from __future__ import annotations

# controller name -> (drive mode, gains preset)
CONTROLLERS: dict[str, tuple[str, str]] = {
    "open-loop": ("open-loop", "wheel-pid"),
    "wheel-pid": ("wheel-pid", "wheel-pid"),
    "frame-simple": ("frame-simple", "frame-simple"),
    "frame-advanced": ("frame-advanced", "frame-advanced"),
    # the frame-advanced loops with the heading hold: the profiles' default (issue 20; docs/core.md)
    "heading-hold": ("frame-advanced", "heading-hold"),
}
