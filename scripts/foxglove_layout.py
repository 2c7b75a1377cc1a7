#!/usr/bin/env python3
"""Write the Foxglove layout of the live view and the recordings: docs/foxglove/nao_foql_layout.json.

    python scripts/foxglove_layout.py [--output PATH]

Built with the Foxglove SDK's layout types (foxglove.layouts), so the file is
what Foxglove imports ("Layouts" > "Import from file"). One layout serves both
ways of watching: live (`bringup.py --foxglove`, Open connection > Foxglove
WebSocket) and a recording (`--record`, open the .mcap): the topics and the
frames are named alike in both. A test checks that the file in docs/ is what
this script writes, and that every topic it shows is one the graph publishes.

The 3D panel is fixed in `map` and follows `base_link`: scan, local map,
smoothed path (/foql/path, the path the controller follows) and the
planner's grid path (/foql/path_raw, when the planner publishes it),
landmarks with their covariance ellipses (/slam/landmark_markers), particles,
FastSLAM's pose with covariance, the ground truth, the goal, the robot model
(/robot_description, joints from /joint_states). Beside it: the tracking
error, d_ro and the planner's statistics.
"""
import argparse
import sys
from pathlib import Path

from venv_bootstrap import REPO_ROOT, ensure_venv

ensure_venv()

import foxglove.layouts as fl  # noqa: E402

OUTPUT = REPO_ROOT / 'docs' / 'foxglove' / 'nao_foql_layout.json'


def three_d_panel():
    topics = {
        '/scan': fl.BaseRendererLaserScanTopicSettings(visible=True, point_size=4.0, color_mode='flat',
                                                        flat_color='#ff3b30'),
        '/foql/local_map': fl.BaseRendererRosOccupancyGridTopicSettings(visible=True, color_mode='costmap',
                                                                          alpha=0.6, frame_locked=False),
        '/foql/local_map/moving': fl.BaseRendererPointCloudTopicSettings(visible=True, point_size=5.0,
                                                                         color_mode='flat', flat_color='#ff9500'),
        '/sim/obstacles': fl.BaseRendererRosMarkerTopicSettings(visible=True),
        '/foql/path': fl.BaseRendererPosesTopicSettings(visible=True, type='line', line_width=0.03,
                                                        gradient=('#0a84ff', '#0a84ff')),
        '/foql/path_raw': fl.BaseRendererPosesTopicSettings(visible=True, type='line', line_width=0.015,
                                                            gradient=('#8e8e93', '#8e8e93')),
        '/slam/landmark_markers': fl.BaseRendererRosMarkerTopicSettings(visible=True),
        '/slam/particles': fl.BaseRendererPosesTopicSettings(visible=True, type='arrow',
                                                             arrow_scale=(0.08, 0.01, 0.01)),
        '/slam/pose': fl.BaseRendererPoseTopicSettings(visible=True, type='arrow', color='#34c759',
                                                       show_covariance=True, covariance_color='#34c75966'),
        '/sim/ground_truth': fl.BaseRendererPoseTopicSettings(visible=True, type='arrow', color='#000000'),
        '/foql/goal': fl.BaseRendererPoseTopicSettings(visible=True, type='axis', axis_scale=0.3),
    }
    layers = {
        'grid': fl.BaseRendererGridLayerSettings(visible=True, frame_id='map', size=10.0, divisions=20,
                                                  color='#24824480'),
        'robot': fl.BaseRendererUrdfLayerSettings(visible=True, source_type='topic', topic='/robot_description',
                                                  control_mode='jointStates', joint_states_topic='/joint_states',
                                                  display_mode='visual', fallback_color='#c7c7cc'),
    }
    title = 'map: scan, local map and its moving returns, moving bodies, paths, landmarks, particles, robot'
    return fl.ThreeDeePanel(title=title, config=fl.ThreeDeeConfig(
        fixed_frame='map', follow_tf='base_link', follow_mode='follow-position', topics=topics, layers=layers,
        camera_state=fl.ThreeDeeCameraState(perspective=False, distance=6.0, phi=0.0, theta_offset=0.0)))


def plot(title, *series, y_label):
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=value, label=label) for value, label in series], show_legend=True,
        y_axis_label=y_label, time_range='all'))


def layout():
    tracking = plot('tracking error (PI^alpha controller)',
                    ('/fpi/error.position_error', 'position error'),
                    ('/fpi/error.lateral_error', 'lateral error'),
                    ('/fpi/error.longitudinal_error', 'longitudinal error'), y_label='m')
    heading = plot('heading error', ('/fpi/error.heading_error', 'heading error'), y_label='rad')
    d_ro = plot('d_ro (robot to obstacle, at each alert)', ('/foql/alert.d_ro', 'd_ro'), y_label='m')
    planner = plot('planner: episodes and plan time', ('/foql/stats.episodes', 'episodes'),
                   ('/foql/stats.planning_time_ms', 'plan time [ms]'), ('/foql/stats.path_steps', 'path steps'),
                   y_label='episodes, ms, steps')
    stats = fl.RawMessagesPanel(title='planner: the last plan', config=fl.RawMessagesConfig(
        topic_path='/foql/stats', expansion='all'))
    side = fl.SplitContainer(direction='column', items=[fl.SplitItem(content=panel) for panel in (
        tracking, heading, d_ro, planner, stats)])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=2, content=three_d_panel()), fl.SplitItem(proportion=1, content=side)]))


def layout_json():
    import json
    return json.dumps(json.loads(layout().to_json()), indent=2) + '\n'


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--output', type=Path, default=OUTPUT)
    args = parser.parse_args()
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(layout_json())
    print(f'foxglove_layout: wrote {args.output}')


if __name__ == '__main__':
    sys.exit(main())
