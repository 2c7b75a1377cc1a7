"""ROS parameters of this package's nodes: declared with descriptors, validated the same way at start and at runtime.

A node lists its parameters as `Spec`s. `declare()` declares each with a
ParameterDescriptor (description, range, read-only unless it may change at
runtime) and returns the start values. `watch()` registers the runtime path:
an on-set callback that builds the node's configuration from the current
values merged with the requested ones, with the very function used at start,
and refuses the change with that function's reason if it raises ValueError;
after ROS has stored the values, a post-set callback hands the accepted
configuration to the node. So `ros2 param get` never reports a value the node
does not use: a value is stored only if the node took it.

(Each node package has its own copy of these few lines: packages meet only on
topics and import nothing from each other.)
"""
from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult


@dataclass(frozen=True)
class Spec:
    """One parameter: name, default (its type is the parameter's type), what it means, where it may lie."""
    name: str
    default: object
    description: str
    runtime: bool = False          # may change while the node runs (else read-only)
    low: float | None = None       # inclusive range, shown by `ros2 param describe` and enforced by ROS
    high: float | None = None


def descriptor(spec: Spec) -> ParameterDescriptor:
    result = ParameterDescriptor(description=spec.description, read_only=not spec.runtime)
    if spec.low is not None or spec.high is not None:
        if isinstance(spec.default, bool) or not isinstance(spec.default, (int, float)):
            raise TypeError(f'parameter {spec.name}: a range needs a numeric default')
        if isinstance(spec.default, int):
            result.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
        else:
            result.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                              to_value=float(spec.high), step=0.0)]
    return result


def declare(node, specs) -> dict:
    """Declare every spec on node; return {name: value} as given at start (params file, -p overrides)."""
    return {spec.name: node.declare_parameter(spec.name, spec.default, descriptor(spec)).value for spec in specs}


def watch(node, specs, build, apply) -> None:
    """Validate runtime changes with build(values) -> config (ValueError: refused), then apply(config, changed).

    build is the function the node used at start on declare()'s values; apply receives its result once
    ROS has stored the new values, and the names that changed.
    """
    names = {spec.name for spec in specs}
    pending = {}

    def values_with(parameters):
        values = {name: node.get_parameter(name).value for name in names}
        values.update({p.name: p.value for p in parameters if p.name in names})
        return values

    def on_set(parameters):
        ours = [p for p in parameters if p.name in names]
        if not ours:
            return SetParametersResult(successful=True)
        try:
            pending['config'] = build(values_with(ours))
        except ValueError as error:
            reason = f'{", ".join(p.name for p in ours)} refused: {error}'
            node.get_logger().warn(reason)
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def on_stored(parameters):
        ours = [p.name for p in parameters if p.name in names]
        if ours and 'config' in pending:
            apply(pending.pop('config'), ours)

    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(on_stored)
