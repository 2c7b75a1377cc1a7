"""Whether the live view's address is reachable from other hosts, and the warning that goes with it.

The Foxglove WebSocket protocol has no authentication: whoever reaches the
server's address sees every topic. So it binds to 127.0.0.1 unless asked.
"""
import ipaddress


def is_loopback(host):
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def no_authentication_warning(host, port):
    return (f'the Foxglove WebSocket server listens on {host}:{port}, not loopback: the protocol has no '
            f'authentication, anyone who reaches that address sees every topic of the graph')
