"""Supply chain: requirements.txt pins every package with its hashes, the venv holds exactly
those versions, and set-up refuses a file whose hash differs (README 'Pinned requirements')."""
import base64
import hashlib
import importlib.metadata
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[2]
REQUIREMENTS = REPO / 'requirements.txt'
HASH = re.compile(r'--hash=sha256:[0-9a-f]{64}$')
MISMATCH = 'THESE PACKAGES DO NOT MATCH THE HASHES FROM THE REQUIREMENTS FILE'


def logical_lines(path):
    """The requirement lines of a requirements file, continuation lines joined, comments dropped."""
    joined = re.sub(r'\\\n', ' ', path.read_text())
    for line in joined.splitlines():
        line = re.sub(r'(^|\s)#.*$', '', line).strip()
        if line:
            yield line


def parse(path):
    """[(Requirement, [hash options])] for every line of a hash-pinned requirements file."""
    entries = []
    for line in logical_lines(path):
        spec, *options = re.split(r'\s+(?=--)', line)
        entries.append((Requirement(spec), options))
    return entries


def pinned_versions():
    """{name: version} of the requirements that apply to this interpreter."""
    pins = {}
    for requirement, _ in parse(REQUIREMENTS):
        if requirement.marker is None or requirement.marker.evaluate():
            (spec,) = requirement.specifier
            pins[canonicalize_name(requirement.name)] = spec.version
    return pins


def test_every_requirement_is_pinned_with_its_hashes():
    entries = parse(REQUIREMENTS)
    assert len(entries) > 100, 'requirements.txt must list transitive packages too (make pins)'
    names = [canonicalize_name(requirement.name) for requirement, _ in entries]
    for requirement, options in entries:
        specs = list(requirement.specifier)
        assert len(specs) == 1 and specs[0].operator == '==' and '*' not in specs[0].version, \
            f'{requirement}: every requirement must be pinned with ==, run make pins'
        assert options and all(HASH.match(option) for option in options), \
            f'{requirement}: needs --hash=sha256:... options and nothing else, run make pins'
    for name in ('pip', 'setuptools', 'wheel', 'ros-jazzy-rclpy', 'numba', 'llvmlite', 'colcon-core'):
        assert name in names, f'{name} is not in requirements.txt'


def test_every_direct_pin_of_requirements_in_is_in_requirements_txt():
    pins = {canonicalize_name(r.name): str(r.specifier) for r, _ in parse(REQUIREMENTS)}
    for requirement, _ in parse(REPO / 'requirements.in'):
        name = canonicalize_name(requirement.name)
        assert pins.get(name) == str(requirement.specifier), \
            f'requirements.in has {requirement} but requirements.txt {name}{pins.get(name)}: run make pins'


def installed_by_pip():
    """{name: version} of the venv's distributions, less the project's own and the ros wheels' parts.

    Skipped: editable installs (the ament_python packages), nao_foql_msgs (installed by CMake) and the
    egg-info directories that ros-* wheels carry inside them (rclpy, std_msgs, ...), which pip
    did not install by themselves: another distribution's RECORD lists them."""
    distributions = list(importlib.metadata.distributions())
    owner = {}
    for dist in distributions:
        for file in dist.files or ():
            if file.name in ('PKG-INFO', 'METADATA'):
                owner[Path(dist.locate_file(file)).resolve()] = Path(dist._path).resolve()
    found = {}
    for dist in distributions:
        name = canonicalize_name(dist.metadata['Name'])
        direct_url = dist.read_text('direct_url.json')
        if direct_url and json.loads(direct_url).get('dir_info', {}).get('editable'):
            continue
        if name == 'nao-foql-msgs':
            continue
        metadata = Path(dist._path).resolve()
        if any(owner.get(metadata / part, metadata) != metadata for part in ('PKG-INFO', 'METADATA')):
            continue
        found[name] = dist.version
    return found


def test_the_venv_holds_exactly_the_pinned_versions():
    pins = pinned_versions()
    installed = installed_by_pip()
    assert 'rclpy' not in installed and 'ros-rclpy' in installed
    wrong = {name: (version, pins.get(name)) for name, version in installed.items() if pins.get(name) != version}
    assert not wrong, f'installed (version, pinned) differ, not in requirements.txt at that version: {wrong}'
    missing = sorted(set(pins) - set(installed))
    assert not missing, f'pinned but not installed: {missing} (make setup)'


def tiny_wheel(directory, name='nao_foql_tiny', version='0.1'):
    """A valid pure-Python wheel, built here so the test needs no registry."""
    dist_info = f'{name}-{version}.dist-info'
    files = {
        f'{name}.py': b'VALUE = 1\n',
        f'{dist_info}/METADATA': f'Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n'.encode(),
        f'{dist_info}/WHEEL': b'Wheel-Version: 1.0\nGenerator: nao-foql-test\nRoot-Is-Purelib: true\nTag: py3-none-any\n',
    }
    record = []
    for path, data in files.items():
        digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b'=').decode()
        record.append(f'{path},sha256={digest},{len(data)}')
    record.append(f'{dist_info}/RECORD,,')
    files[f'{dist_info}/RECORD'] = ('\n'.join(record) + '\n').encode()
    wheel = Path(directory) / f'{name}-{version}-py3-none-any.whl'
    with zipfile.ZipFile(wheel, 'w') as archive:
        for path, data in files.items():
            archive.writestr(path, data)
    return wheel, hashlib.sha256(wheel.read_bytes()).hexdigest()


def offline_pip_env(wheels):
    """pip with no config files, no index, only the local wheel directory."""
    env = {key: value for key, value in os.environ.items() if not key.startswith('PIP_')}
    env.update(PIP_CONFIG_FILE=os.devnull, PIP_NO_INDEX='1', PIP_FIND_LINKS=str(wheels),
               PIP_DISABLE_PIP_VERSION_CHECK='1')
    return env


@pytest.mark.slow
def test_pip_refuses_a_file_whose_hash_differs(tmp_path):
    wheels = tmp_path / 'wheels'
    wheels.mkdir()
    wheel, digest = tiny_wheel(wheels)
    env = offline_pip_env(wheels)

    def download(pinned_hash):
        requirements = tmp_path / 'requirements.txt'
        requirements.write_text(f'nao_foql_tiny==0.1 --hash=sha256:{pinned_hash}\n')
        out = tmp_path / 'out'
        shutil.rmtree(out, ignore_errors=True)
        result = subprocess.run([sys.executable, '-m', 'pip', 'download', '--no-deps', '-d', str(out),
                                 '-r', str(requirements)], capture_output=True, text=True, env=env, timeout=120)
        return result, sorted(p.name for p in out.glob('*'))

    result, saved = download(digest)
    assert result.returncode == 0, result.stdout + result.stderr
    assert saved == [wheel.name]

    wrong = hashlib.sha256(b'not the wheel').hexdigest()
    result, saved = download(wrong)
    assert result.returncode != 0
    assert MISMATCH in result.stderr and f'Expected sha256 {wrong}' in result.stderr and digest in result.stderr
    assert saved == []


@pytest.mark.slow
def test_make_setup_stops_with_one_line_saying_what_happened(tmp_path):
    """The Makefile's requirements step, on a venv of its own: a wrong hash stops it with
    pip's message and the project's own line, installs nothing and leaves no stamp."""
    wheels = tmp_path / 'wheels'
    wheels.mkdir()
    _, digest = tiny_wheel(wheels)
    work = tmp_path / 'repo'
    (work / 'tools').mkdir(parents=True)
    shutil.copy(REPO / 'Makefile', work / 'Makefile')
    shutil.copy(REPO / 'tools' / 'check_system.sh', work / 'tools' / 'check_system.sh')
    env = offline_pip_env(wheels)
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    env.pop('VIRTUAL_ENV', None)
    subprocess.run([sys.executable, '-m', 'venv', str(work / '.venv')], check=True, env=env, timeout=120)
    (work / '.venv' / '.stamp-venv').touch()
    stamp = work / '.venv' / '.stamp-requirements'

    def make_requirements(pinned_hash):
        (work / 'requirements.txt').write_text(f'nao_foql_tiny==0.1 --hash=sha256:{pinned_hash}\n')
        return subprocess.run(['make', '--no-print-directory', '.venv/.stamp-requirements'], cwd=work,
                              capture_output=True, text=True, env=env, timeout=300)

    result = make_requirements(hashlib.sha256(b'tampered').hexdigest())
    output = result.stdout + result.stderr
    assert result.returncode != 0, output
    assert MISMATCH in output
    ours = [line for line in output.splitlines() if line.startswith('nao-foql setup: a downloaded file')]
    assert len(ours) == 1 and 'requirements.txt' in ours[0] and "README 'Pinned requirements'" in ours[0], output
    assert not stamp.exists()
    assert not list((work / '.venv' / 'lib').glob('python3*/site-packages/nao_foql_tiny*'))

    (work / 'requirements.txt').write_text('nao_foql_tiny==0.1\n')
    result = subprocess.run(['make', '--no-print-directory', '.venv/.stamp-requirements'], cwd=work,
                            capture_output=True, text=True, env=env, timeout=300)
    assert result.returncode != 0 and "run 'make pins'" in result.stdout + result.stderr, result.stdout + result.stderr

    result = make_requirements(digest)
    assert result.returncode == 0, result.stdout + result.stderr
    assert stamp.exists()
    assert list((work / '.venv' / 'lib').glob('python3*/site-packages/nao_foql_tiny-0.1.dist-info'))
