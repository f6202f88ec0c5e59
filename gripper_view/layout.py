"""The Foxglove layout of the view, config/foxglove/phri_gripper.json, built with foxglove-sdk's
layout types (so it is the app's format, not a hand-written guess):

    .venv/bin/python -m gripper_view.layout [--check]

Left, the 3D view in gripper_link: the URDF from `robot_description`, its links placed by
the view's transforms, and `markers`. Right: the wrench estimated against true (force X,
force Z, torque Z), the grip command, the twist command, and the diagnostics. `--check`
exits 1 if the committed file is not what this module builds (the tests run it)."""
import argparse
import sys
from pathlib import Path

import foxglove.layouts as fl

from msg_conventions import names

PATH = Path(__file__).resolve().parent.parent / 'config' / 'foxglove' / 'phri_gripper.json'


def topic(relative: str) -> str:
    return names.bag_topic(relative)


def wrench_plot(title: str, field: str, unit: str) -> fl.SplitItem:
    series = [fl.PlotSeries(value=f'{topic(names.INTERACTION_WRENCH)}.wrench.{field}', label='estimated'),
              fl.PlotSeries(value=f'{topic(names.GROUND_TRUTH_WRENCH)}.wrench.{field}', label='true',
                            line_style='dashed')]
    return fl.SplitItem(content=fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=series, y_axis_label=unit, show_legend=True, time_window_mode='sliding', following_view_width=10.0)))


def build(n_fingers: int = 4) -> fl.Layout:
    scene = fl.ThreeDeePanel(title='gripper', config=fl.ThreeDeeConfig(
        follow_tf=names.DEFAULT_FRAME, fixed_frame=names.DEFAULT_FRAME,
        camera_state=fl.ThreeDeeCameraState(distance=0.45, perspective=True, phi=60.0, theta_offset=30.0,
                                            target=(0.0, 0.0, 0.0)),
        layers={'grid': fl.BaseRendererGridLayerSettings(frame_id=names.DEFAULT_FRAME, size=0.4, divisions=8),
                'urdf': fl.BaseRendererUrdfLayerSettings(label='gripper', source_type='topic',
                                                         topic=topic('robot_description'),
                                                         control_mode='transforms')},
        topics={topic('markers'): fl.BaseRendererRosMarkerTopicSettings(visible=True)}))
    grip = [fl.PlotSeries(value=f'{topic(names.GRIP_CMD)}.effort[{i}]', label=f'finger {i + 1}')
            for i in range(n_fingers)]
    twist = [fl.PlotSeries(value=f'{topic(names.TWIST_CMD)}.twist.linear.x', label='vx [m/s]'),
             fl.PlotSeries(value=f'{topic(names.TWIST_CMD)}.twist.angular.z', label='wz [rad/s]')]
    plots = fl.SplitContainer(direction='column', items=[
        wrench_plot('force X', 'force.x', 'N'), wrench_plot('force Z', 'force.z', 'N'),
        wrench_plot('torque Z', 'torque.z', 'N·m'),
        fl.SplitItem(content=fl.PlotPanel(title='grip command (goal PWM duty)', config=fl.PlotConfig(
            paths=grip, show_legend=True, time_window_mode='sliding', following_view_width=10.0))),
        fl.SplitItem(content=fl.PlotPanel(title='twist command', config=fl.PlotConfig(
            paths=twist, show_legend=True, time_window_mode='sliding', following_view_width=10.0))),
        fl.SplitItem(content=fl.DiagnosticsSummaryPanel(title='diagnostics', config=fl.DiagnosticsSummaryConfig(
            topic_to_render=names.DIAGNOSTICS, sort_by_level=True))),
    ])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=scene), fl.SplitItem(proportion=2, content=plots)]))


def text() -> str:
    import json
    return json.dumps(json.loads(build().to_json()), indent=2, ensure_ascii=False) + '\n'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='exit 1 if the committed layout is out of date')
    args = parser.parse_args(argv)
    if args.check:
        same = PATH.is_file() and PATH.read_text() == text()
        print(f'{PATH}: {"up to date" if same else "out of date: run python -m gripper_view.layout"}')
        return 0 if same else 1
    PATH.parent.mkdir(parents=True, exist_ok=True)
    PATH.write_text(text())
    print(f'wrote {PATH}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
