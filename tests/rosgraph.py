"""Test harness for ROS graph tests: isolated DDS traffic, node processes, waiting.

Every graph gets its own ROS_DOMAIN_ID (claimed with a lock file so concurrent
test runs on one machine never share one), localhost-only discovery and its own
ROS_LOG_DIR. Node processes run in their own process group, and the group is
killed when the graph closes (and by the kernel if pytest itself dies), so no
process outlives its test. Waiting is always
on a condition (discovery, a message count) with a timeout, never a fixed sleep.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from process_guard import die_with_parent
from ros_domains import claim_domain_id
from rosgraph_types import message_class  # noqa: F401  (re-exported for tests)

RESEND_AFTER_S = 3.0   # a parameter request unanswered this long is sent again (RosGraph.call)


def isolated_env(domain_id, log_dir):
    """The environment variables that isolate one graph's traffic and logs."""
    return {
        'ROS_DOMAIN_ID': str(domain_id),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_LOG_DIR': str(log_dir),
        'PYTHONUNBUFFERED': '1',
    }


class NodeProcess:
    """One OS process of the graph, in its own process group, logging to a file."""

    def __init__(self, name, argv, env, log_path):
        self.name = name
        self.log_path = log_path
        self.may_exit = False  # set for processes that end by themselves (spin_until then ignores their exit)
        self._log = open(log_path, 'wb')
        self.popen = subprocess.Popen(
            argv, env=env, stdout=self._log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, preexec_fn=die_with_parent)

    @property
    def pid(self):
        return self.popen.pid

    def running(self):
        return self.popen.poll() is None

    def log_tail(self, lines=30):
        self._log.flush()
        text = Path(self.log_path).read_text(errors='replace').splitlines()
        return '\n'.join(text[-lines:])

    def group_alive(self):
        try:
            os.killpg(self.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True

    def stop(self, timeout=10.0):
        """SIGINT the group, then SIGKILL whatever is left after timeout; wait for the group to be gone."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGKILL, 5.0)):
            if not self.group_alive():
                break
            try:
                os.killpg(self.pid, sig)
            except ProcessLookupError:
                break
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline:
                self.popen.poll()
                if not self.group_alive():
                    break
                time.sleep(0.02)
        self.popen.wait(timeout=5.0)
        self._log.close()
        if self.group_alive():
            raise RuntimeError(f'process group of {self.name} (pid {self.pid}) survived SIGKILL')
        return self.popen.returncode


class RosGraph:
    """An isolated ROS graph for one test: a probe node in this process plus node processes."""

    def __init__(self, work_dir):
        self.work_dir = Path(work_dir)
        self.domain_id, self._domain_lock = claim_domain_id()
        log_dir = self.work_dir / 'ros_log'
        log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ, **isolated_env(self.domain_id, log_dir))
        self._saved_env = {key: os.environ.get(key) for key in self.env}
        os.environ.update(self.env)
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.node = rclpy.create_node('test_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.processes = []

    def start(self, name, argv):
        """Start argv (a list; a leading 'python' means this interpreter) as a node process."""
        if argv[0] == 'python':
            argv = [sys.executable] + list(argv[1:])
        process = NodeProcess(name, argv, self.env, self.work_dir / f'{name}.log')
        self.processes.append(process)
        return process

    def start_module(self, name, module, *args):
        """Start `python -m module args...` as a node process."""
        return self.start(name, ['python', '-m', module, *args])

    def spin_until(self, condition, timeout, what):
        """Spin the probe node until condition() is true; TimeoutError naming what and the logs."""
        deadline = time.monotonic() + timeout
        while not condition():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f'timed out after {timeout:.1f} s waiting for {what}\n{self.describe_processes()}')
            for process in self.processes:
                if not process.running() and not process.may_exit:
                    raise RuntimeError(
                        f'{process.name} exited with code {process.popen.returncode} while waiting for {what}\n'
                        f'{process.log_tail()}')
            self.executor.spin_once(timeout_sec=min(0.05, remaining))

    def wait_for_exit(self, process, timeout):
        """Spin until process exits; return its exit code (TimeoutError with its log if it does not)."""
        deadline = time.monotonic() + timeout
        while process.running():
            if time.monotonic() > deadline:
                raise TimeoutError(f'{process.name} still running after {timeout:.0f} s\n{process.log_tail(60)}')
            self.executor.spin_once(timeout_sec=0.05)
        return process.popen.returncode

    def wait_for_publisher(self, topic, timeout=20.0):
        self.spin_until(lambda: self.node.count_publishers(topic) > 0, timeout, f'a publisher on {topic}')

    def wait_for_subscriber(self, topic, timeout=20.0):
        self.spin_until(lambda: self.node.count_subscribers(topic) > 0, timeout, f'a subscriber on {topic}')

    def subscribe(self, topic, msg_type, qos=10):
        """Subscribe and return the list the messages are appended to."""
        received = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def wait_for_messages(self, topic, msg_type, count=1, timeout=20.0, qos=10, received=None):
        """Return the first `count` messages on topic (subscribing now unless `received` is given)."""
        if received is None:
            received = self.subscribe(topic, msg_type, qos)
        self.spin_until(lambda: len(received) >= count, timeout, f'{count} message(s) on {topic}')
        return received[:count]

    def call(self, service_type, name, request, timeout=20.0, idempotent=None):
        """Call a service once it is available and return the response.

        service_is_ready sees the server's request reader, not that the server has matched this client's
        response reader: Fast DDS then drops the response ("failed to send response (timeout)", seen in
        full runs). An idempotent request is therefore sent again every RESEND_AFTER_S until one is
        answered; any other is sent once. A parameter service's request (rcl_interfaces) is idempotent
        unless the caller says otherwise; for any other service the caller says so.
        """
        client = self.node.create_client(service_type, name)
        self.spin_until(client.service_is_ready, timeout, f'service {name}')
        resend = service_type.__module__.startswith('rcl_interfaces.') if idempotent is None else idempotent
        futures = [client.call_async(request)]
        answered = lambda: any(future.done() for future in futures)  # noqa: E731
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            try:
                self.spin_until(answered, min(remaining, RESEND_AFTER_S) if resend else remaining,
                                f'a response from {name}')
                break
            except TimeoutError:
                if not resend or remaining <= RESEND_AFTER_S:
                    raise
                futures.append(client.call_async(request))
        return next(future for future in futures if future.done()).result()

    def set_parameters(self, node_name, timeout=20.0, **values):
        """Set parameters of a node through its parameter service (as `ros2 param set` does); the results."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()
                                                    for name, value in values.items()])
        return self.call(SetParameters, f'/{node_name}/set_parameters', request, timeout).results

    def get_parameters(self, node_name, *names, timeout=20.0):
        """{name: value} of a node's parameters through its parameter service (as `ros2 param get` does)."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        response = self.call(GetParameters, f'/{node_name}/get_parameters', GetParameters.Request(names=list(names)),
                             timeout)
        return {name: parameter_value_to_python(value) for name, value in zip(names, response.values)}

    def describe_processes(self):
        return '\n'.join(
            f'--- {p.name} (pid {p.pid}, {"running" if p.running() else f"exit {p.popen.returncode}"}) ---\n'
            f'{p.log_tail()}' for p in self.processes)

    def close(self):
        """Stop every process (none may outlive the test), then tear the probe down."""
        survivors = []
        for process in self.processes:
            try:
                process.stop()
            except RuntimeError as error:
                survivors.append(str(error))
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        for key, value in self._saved_env.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        self._domain_lock.close()
        if survivors:
            raise RuntimeError('; '.join(survivors))
