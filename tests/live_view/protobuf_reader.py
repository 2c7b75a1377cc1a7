"""Just enough of the protobuf wire format to read foxglove.FrameTransforms (no protobuf package here)."""
import struct


def _varint(data, i):
    value, shift = 0, 0
    while True:
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if not byte & 0x80:
            return value, i


def fields(data):
    """[(field number, value)]: ints for varints, floats for fixed64 (doubles), bytes for length-delimited."""
    out, i = [], 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(data, i)
        elif wire == 1:
            value, i = struct.unpack_from('<d', data, i)[0], i + 8
        elif wire == 2:
            length, i = _varint(data, i)
            value, i = bytes(data[i:i + length]), i + length
        elif wire == 5:
            value, i = struct.unpack_from('<f', data, i)[0], i + 4
        else:
            raise ValueError(f'wire type {wire} not supported')
        out.append((number, value))
    return out


def _vector(data, names):
    values = dict.fromkeys(names, 0.0)
    for number, value in fields(data):
        values[names[number - 1]] = value
    return tuple(values[name] for name in names)


def frame_transforms(data):
    """foxglove.FrameTransforms bytes -> [(parent, child, (x, y, z), (qx, qy, qz, qw))]."""
    result = []
    for number, transform in fields(data):
        if number != 1:
            continue
        parent = child = ''
        translation, rotation = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
        for field, value in fields(transform):
            if field == 2:
                parent = value.decode()
            elif field == 3:
                child = value.decode()
            elif field == 4:
                translation = _vector(value, ('x', 'y', 'z'))
            elif field == 5:
                rotation = _vector(value, ('x', 'y', 'z', 'w'))
        result.append((parent, child, translation, rotation))
    return result
