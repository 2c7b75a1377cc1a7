"""Fixtures of the bridge tests: fake NAOqi robots (fake_naoqi.py), in this process or in their own."""
import pytest

from fake_naoqi import InProcessFakeNaoqi, start_fake_naoqi
from nao_foql_sim.naoqi_client import ConnectionSettings
from nao_foql_sim.naoqi_link import LinkConfig, RobotLink


@pytest.fixture
def fake_robot():
    """A fake NAOqi in this process, serving the paper scenario on a free loopback port."""
    fake = InProcessFakeNaoqi()
    try:
        yield fake
    finally:
        fake.close()


@pytest.fixture
def fake_naoqi_process(tmp_path):
    """A fake NAOqi process serving the paper scenario on a free loopback port (.port, .url, .kill())."""
    fake = start_fake_naoqi(tmp_path)
    try:
        yield fake
    finally:
        fake.stop()


@pytest.fixture
def make_link():
    """make_link(fake, recorder, **LinkConfig options) -> RobotLink; every link is closed at the end of the test.

    A libqi session left open when the interpreter exits aborts it, so a failing
    test must not leave one behind.
    """
    links = []

    def make(fake, recorder, **options):
        connection = ConnectionSettings('127.0.0.1', fake.port, connect_timeout_s=2.0, call_timeout_s=1.0)
        links.append(RobotLink(LinkConfig(connection=connection, **options), recorder))
        return links[-1]

    yield make
    for link in links:
        link.close()
