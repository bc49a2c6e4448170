"""The Foxglove layout botlab ships (foxglove/botlab-layout.json), built with the
SDK's own layout types (``foxglove.layouts``) from the topics of ``channels``.

    python -m botlab.view.layout --write     # regenerates the file (the tests fail while it is stale)

Left, a 3D panel that follows base_link: the maze's walls and planned path,
the robot's body, its true (orange) and odometry (blue) trails and poses.
Right, a plot of the wheel speeds (commanded against measured, both wheels),
a plot of the body velocity, and the log of phases and warnings.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import foxglove.layouts as fl

from botlab.view.channels import BASE_LINK, WORLD

LAYOUT_PATH = Path(__file__).resolve().parents[3] / "foxglove" / "botlab-layout.json"

# The trails' and poses' colours (channels.py draws the trails with the same).
TRUE_COLOR = "#ff8c1a"
ODOMETRY_COLOR = "#338cff"
LEFT_COLOR, RIGHT_COLOR = "#2ca02c", "#d62728"


def _three_d() -> fl.ThreeDeePanel:
    return fl.ThreeDeePanel(title="maze (follows base_link)", config=fl.ThreeDeeConfig(
        follow_tf=BASE_LINK, fixed_frame=WORLD, follow_mode="follow-position",
        camera_state=fl.ThreeDeeCameraState(distance=3.5, perspective=True, phi=50.0, theta_offset=-90.0,
                                            target_offset=(0.0, 0.0, 0.0)),
        scene=fl.BaseRendererSceneSettings(enable_stats=False),
        layers={"grid": fl.BaseRendererGridLayerSettings(frame_id=WORLD, size=10.0, divisions=20)},
        topics={
            "/scene/maze": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            "/scene/robot": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            "/scene/trails": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            "/pose/true": fl.BaseRendererPoseTopicSettings(visible=True, type="arrow", color=TRUE_COLOR,
                                                           arrow_scale=(0.25, 0.04, 0.04)),
            "/pose/odometry": fl.BaseRendererPoseTopicSettings(visible=True, type="arrow", color=ODOMETRY_COLOR,
                                                               arrow_scale=(0.25, 0.04, 0.04)),
        }))


def _series(path: str, label: str, color: str, style: str = "solid") -> fl.PlotSeries:
    return fl.PlotSeries(value=path, label=label, color=color, line_style=style, enabled=True)


def _wheel_plot() -> fl.PlotPanel:
    return fl.PlotPanel(title="wheel speeds (m/s): commanded vs measured", config=fl.PlotConfig(
        paths=[
            _series("/telemetry.wheels.commanded_left_m_s", "left commanded", LEFT_COLOR, "dashed"),
            _series("/telemetry.wheels.measured_left_m_s", "left measured", LEFT_COLOR),
            _series("/telemetry.wheels.commanded_right_m_s", "right commanded", RIGHT_COLOR, "dashed"),
            _series("/telemetry.wheels.measured_right_m_s", "right measured", RIGHT_COLOR),
        ],
        show_legend=True, legend_display="top", x_axis_val="timestamp", y_axis_label="m/s"))


def _body_plot() -> fl.PlotPanel:
    return fl.PlotPanel(title="body velocity: commanded vs measured", config=fl.PlotConfig(
        paths=[
            _series("/telemetry.body_velocity.commanded_v_m_s", "v commanded (m/s)", LEFT_COLOR, "dashed"),
            _series("/telemetry.body_velocity.measured_v_m_s", "v measured (m/s)", LEFT_COLOR),
            _series("/telemetry.body_velocity.commanded_w_rad_s", "w commanded (rad/s)", RIGHT_COLOR, "dashed"),
            _series("/telemetry.body_velocity.measured_w_rad_s", "w measured (rad/s)", RIGHT_COLOR),
        ],
        show_legend=True, legend_display="top", x_axis_val="timestamp"))


def _log() -> fl.LogPanel:
    return fl.LogPanel(title="phases and warnings", config=fl.LogConfig(topic_to_render="/log", show_level=True,
                                                                         show_time=True))


def botlab_layout() -> fl.Layout:
    right = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=2, content=_wheel_plot()),
        fl.SplitItem(proportion=2, content=_body_plot()),
        fl.SplitItem(proportion=1, content=_log()),
    ])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=_three_d()),
        fl.SplitItem(proportion=2, content=right),
    ]))


def layout_text() -> str:
    """The layout file's text: the SDK's JSON, indented for a reader and a diff."""
    return json.dumps(json.loads(botlab_layout().to_json()), indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help=f"write {LAYOUT_PATH}")
    args = parser.parse_args(argv)
    text = layout_text()
    if args.write:
        from botlab.atomic import atomic_write_text

        LAYOUT_PATH.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(LAYOUT_PATH, text)
        print(f"wrote {LAYOUT_PATH}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
