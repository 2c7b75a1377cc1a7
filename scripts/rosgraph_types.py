"""Look up ROS message classes by their type names ('pkg/msg/Name' or 'pkg/Name')."""
import importlib


def message_class(type_name):
    parts = type_name.split('/')
    package, kind, name = (parts[0], 'msg', parts[1]) if len(parts) == 2 else parts
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def message_to_dict(message):
    """A message as plain Python data (what `ros2 topic echo` prints), by introspection."""
    if hasattr(message, 'get_fields_and_field_types'):
        return {field: message_to_dict(getattr(message, field)) for field in message.get_fields_and_field_types()}
    if isinstance(message, (list, tuple)) or type(message).__name__ == 'ndarray' or type(message).__name__ == 'array':
        return [message_to_dict(item) for item in message]
    if isinstance(message, bytes):
        return list(message)
    return message
