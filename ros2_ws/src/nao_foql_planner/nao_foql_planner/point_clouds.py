"""(N, 2) map points as a sensor_msgs/PointCloud2 and back, for /foql/local_map/moving.

A PointCloud2 (x, y, z float32, z = 0) is the standard message a viewer draws
as points; sensor_msgs_py, which packs one, is not among the Jazzy wheels, and
numpy does it in two lines.
"""
import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

_FIELDS = [PointField(name=name, offset=4 * index, datatype=PointField.FLOAT32, count=1)
           for index, name in enumerate('xyz')]


def xy_cloud(points_xy, header) -> PointCloud2:
    """The points as an unordered (height 1), dense cloud with header (frame and stamp)."""
    points = np.asarray(points_xy, dtype=np.float32).reshape(-1, 2)
    xyz = np.column_stack([points, np.zeros(len(points), dtype=np.float32)])
    return PointCloud2(header=header, height=1, width=len(points), fields=_FIELDS, is_bigendian=False,
                       point_step=12, row_step=12 * len(points), data=xyz.astype('<f4').tobytes(), is_dense=True)


def cloud_xy(cloud: PointCloud2) -> np.ndarray:
    """(N, 2) float64 x, y of a cloud with float32 fields x and y (other fields and padding allowed); ValueError
    for one without them, with padded rows, or whose data is too short for width x height points."""
    offsets = {field.name: field.offset for field in cloud.fields
               if field.datatype == PointField.FLOAT32 and field.count == 1}
    if 'x' not in offsets or 'y' not in offsets:
        raise ValueError(f'a cloud needs float32 fields x and y, got {[field.name for field in cloud.fields]}')
    count, step = cloud.width * cloud.height, cloud.point_step
    if cloud.height > 1 and cloud.row_step != cloud.width * step:
        raise ValueError(f'rows of {cloud.row_step} bytes for {cloud.width} points of {step}: padded rows')
    if step < max(offsets['x'], offsets['y']) + 4 or len(cloud.data) < count * step:
        raise ValueError(f'{len(cloud.data)} bytes cannot hold {count} points of {step} bytes with x and y')
    rows = np.frombuffer(bytes(cloud.data), dtype=np.uint8)[:count * step].reshape(count, step)
    dtype = np.dtype('>f4' if cloud.is_bigendian else '<f4')
    return np.column_stack([rows[:, offsets[axis]:offsets[axis] + 4].copy().view(dtype).ravel()
                            for axis in 'xy']).astype(float)
