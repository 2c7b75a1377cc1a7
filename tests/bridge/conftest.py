"""Fixtures of the bridge tests: fake NAOqi robots (fake_naoqi.py), in this process or in their own."""
import pytest

from fake_naoqi import InProcessFakeNaoqi, start_fake_naoqi


@pytest.fixture
def fake_robot():
    """A fake NAOqi in this process, serving the paper scenario on a free loopback port."""
    fake = InProcessFakeNaoqi()
    try:
        yield fake
    finally:
        fake.drop()


@pytest.fixture
def fake_naoqi_process(tmp_path):
    """A fake NAOqi process serving the paper scenario on a free loopback port (.port, .url, .kill())."""
    fake = start_fake_naoqi(tmp_path)
    try:
        yield fake
    finally:
        fake.stop()
