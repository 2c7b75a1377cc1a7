"""Naming the publishers of a topic in a warning (this package's nodes warn of a second publisher)."""


def publisher_names(infos) -> str:
    """'/ns/node, /other' for TopicEndpointInfo items (node.get_publishers_info_by_topic), sorted."""
    return ', '.join(sorted(f'{info.node_namespace.rstrip("/")}/{info.node_name}' for info in infos))
