"""ros2msg schema text of a ROS 2 message type, as rosbag2's MCAP writer and Foxglove's ROS 2 bridge give it.

The schema of 'pkg/msg/Name' is its .msg text followed by the definition of
every nested type, each after a line of 80 '=' and a line 'MSG: pkg/Name'.
The .msg files are found under share/<pkg>/msg in the ament prefixes (a
sourced ROS) or in this venv's prefix, where the wheels and nao_foql_msgs
install them. Used by the live view (channel schemas) and by the MCAP
recorder (scripts/mcap_recorder.py): one implementation for both.
"""
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

SEPARATOR = '=' * 80
_PRIMITIVES = {
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32',
    'int64', 'uint64', 'string', 'wstring', 'time', 'duration'}


def field_types(definition, package):
    """Complex field types ('pkg/Name') used by a .msg definition."""
    types = []
    for line in definition.splitlines():
        tokens = line.split('#', 1)[0].split()
        if len(tokens) < 2 or '=' in line.split('#', 1)[0]:
            continue  # blank, comment or constant
        base = re.sub(r'<=\d+', '', re.sub(r'\[[^\]]*\]$', '', tokens[0]))
        if base not in _PRIMITIVES:
            types.append(base if '/' in base else f'{package}/{base}')
    return types


def _prefixes():
    return [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p] + [sys.prefix]


def definition_text(type_name, extra=None):
    """The .msg text of 'pkg/Name': from `extra` ({'pkg/Name': text}) if there, else the ament prefixes."""
    if extra and type_name in extra:
        return extra[type_name]
    package, name = type_name.split('/')
    for prefix in _prefixes():
        path = Path(prefix) / 'share' / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path.read_text()
    raise FileNotFoundError(f'no definition of {type_name} under share/{package}/msg in {_prefixes()}')


@lru_cache(maxsize=None)
def _cached_definition(type_name):
    return message_definition(type_name)


def message_definition(type_name, extra=None):
    """The ros2msg schema text for 'pkg/msg/Name': its .msg plus all nested definitions.

    `extra` supplies definitions of types that are not installed here ({'pkg/Name': .msg text}), e.g.
    tf2_msgs/TFMessage, which no wheel on PyPI carries.
    """
    package, _, name = type_name.split('/')
    root = f'{package}/{name}'
    text = definition_text(root, extra)
    seen, pending, parts = {root}, field_types(text, package), [text]
    while pending:
        nested = pending.pop(0)
        if nested in seen:
            continue
        seen.add(nested)
        nested_text = definition_text(nested, extra)
        parts.append(f'{SEPARATOR}\nMSG: {nested}\n{nested_text}')
        pending.extend(field_types(nested_text, nested.split('/')[0]))
    return '\n'.join(parts)


def cached_message_definition(type_name):
    """message_definition(type_name) of an installed type, read from disk once per process."""
    return _cached_definition(type_name)
