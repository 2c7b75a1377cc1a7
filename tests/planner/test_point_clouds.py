"""xy_cloud / cloud_xy: the moving returns' PointCloud2 both ways, and clouds from elsewhere."""
import numpy as np
import pytest
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from nao_foql_planner.point_clouds import cloud_xy, xy_cloud


def test_points_go_and_come_back_within_float32():
    points = np.array([[1.2345678, -2.5], [0.0, 3.0e-3], [-4.75, 4.75]])
    cloud = xy_cloud(points, Header(frame_id='map'))
    assert (cloud.width, cloud.height, cloud.point_step, cloud.row_step) == (3, 1, 12, 36)
    np.testing.assert_allclose(cloud_xy(cloud), points, atol=1e-6)
    assert cloud_xy(xy_cloud(np.empty((0, 2)), Header())).shape == (0, 2)


def test_a_cloud_of_another_layout_is_read_by_its_fields():
    """x and y swapped in the point, an intensity between, big-endian: as another tool might publish."""
    data = np.array([(7.0, 0.5, 1.0), (8.0, -0.25, 2.0)], dtype=[('y', '>f4'), ('i', '>f4'), ('x', '>f4')])
    cloud = PointCloud2(height=1, width=2, point_step=12, row_step=24, is_bigendian=True, data=data.tobytes(),
                        fields=[PointField(name='y', offset=0, datatype=PointField.FLOAT32, count=1),
                                PointField(name='i', offset=4, datatype=PointField.FLOAT32, count=1),
                                PointField(name='x', offset=8, datatype=PointField.FLOAT32, count=1)])
    np.testing.assert_array_equal(cloud_xy(cloud), [[1.0, 7.0], [2.0, 8.0]])


@pytest.mark.parametrize('change, words', [
    (lambda c: setattr(c, 'fields', c.fields[1:]), 'fields x and y'),
    (lambda c: setattr(c, 'width', c.width + 1), 'cannot hold'),
    (lambda c: setattr(c, 'point_step', 4), 'cannot hold'),
])
def test_a_cloud_that_cannot_hold_its_points_is_refused(change, words):
    cloud = xy_cloud([[1.0, 2.0], [3.0, 4.0]], Header())
    change(cloud)
    with pytest.raises(ValueError, match=words):
        cloud_xy(cloud)
