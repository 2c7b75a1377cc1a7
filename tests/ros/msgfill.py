"""Fill any ROS message with distinct non-default values, by introspection.

Used by the interface round-trip tests so that every field of every project
message (including ones added later) is exercised without listing them by hand.
"""
import importlib
import re

_ARRAY = re.compile(r'^(?P<base>.+)\[(?P<size>\d+)\]$')
_SEQUENCE = re.compile(r'^sequence<(?P<base>[^,>]+)(?:, (?P<bound>\d+))?>$')
_INTEGERS = {'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'byte', 'octet', 'char'}


def _nested_class(type_name):
    package, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


class _Counter:
    def __init__(self, seed):
        self.value = seed

    def next(self):
        self.value += 1
        return self.value


def _value(type_name, counter):
    match = _ARRAY.match(type_name)
    if match:
        return [_value(match['base'], counter) for _ in range(int(match['size']))]
    match = _SEQUENCE.match(type_name)
    if match:
        return [_value(match['base'], counter) for _ in range(3)]
    if type_name in ('float', 'double'):
        return counter.next() + 0.25
    if type_name in _INTEGERS:
        return counter.next() % 100
    if type_name == 'boolean':
        return True
    if type_name.startswith('string') or type_name.startswith('wstring'):
        return f'value {counter.next()}'
    return fill(_nested_class(type_name)(), counter)


def fill(message, counter=None):
    """Return message with every field set to a value unlikely to be its default."""
    counter = counter or _Counter(0)
    for field, type_name in message.get_fields_and_field_types().items():
        value = _value(type_name, counter)
        if type_name in ('byte', 'octet'):
            value = bytes([value])
        elif type_name == 'char':
            value = value % 128
        setattr(message, field, value)
    return message
