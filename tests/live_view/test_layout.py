"""The Foxglove layout in docs/ is the one scripts/foxglove_layout.py writes, and shows only graph topics."""
import json

from foxglove_layout import OUTPUT, layout_json
from test_live_view_graph import GRAPH_TOPICS

PLANNED = {'/foql/path_raw'}
"""The planner's grid path beside the smoothed /foql/path (issue 15, path smoothing); shown once published."""


def topics_in(layout):
    found = set()

    def walk(item):
        if isinstance(item, dict):
            panel = item.get('panelType')
            config = item.get('config', {})
            if panel == 'ThreeDee':
                found.update(config['topics'])
                found.update(layer['topic'] for layer in config['layers'].values() if 'topic' in layer)
                found.update(layer['jointStatesTopic'] for layer in config['layers'].values()
                             if 'jointStatesTopic' in layer)
            elif panel == 'Plot':
                found.update(series['value'].split('.')[0] for series in config['paths'])
            elif panel == 'RawMessages':
                found.add(config['topicPath'].split('.')[0])
            for value in item.values():
                walk(value)
        elif isinstance(item, list):
            for value in item:
                walk(value)
    walk(layout)
    return found


def test_the_layout_in_docs_is_the_generated_one():
    assert OUTPUT.read_text() == layout_json(), 'run: python scripts/foxglove_layout.py'


def test_the_layout_shows_the_view_the_issue_asks_for_from_graph_topics_only():
    layout = json.loads(OUTPUT.read_text())
    topics = topics_in(layout)
    assert topics <= GRAPH_TOPICS | PLANNED, topics - GRAPH_TOPICS - PLANNED
    assert {'/scan', '/foql/local_map', '/foql/path', '/slam/landmark_markers', '/slam/particles',
            '/sim/ground_truth', '/robot_description', '/fpi/error', '/foql/alert', '/foql/stats'} <= topics
