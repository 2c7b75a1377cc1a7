"""Look up ROS message classes by their type names ('pkg/msg/Name' or 'pkg/Name')."""
import importlib


def message_class(type_name):
    parts = type_name.split('/')
    package, kind, name = (parts[0], 'msg', parts[1]) if len(parts) == 2 else parts
    return getattr(importlib.import_module(f'{package}.{kind}'), name)
