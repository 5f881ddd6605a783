"""Node parameters: declared from one table, checked once at start, read-only afterwards.

    values = declare(node, PARAMETERS)   # {name: value}, or ParameterError naming the parameter

A table maps each parameter name to (default, kind, description); kind is bool, int,
float, str or "floats" (a list of numbers). Parameters are declared with dynamic typing so
that a wrong value on the command line (budget:=abc, budget:=1.5) reaches the check and is
refused with the parameter's name, instead of failing inside rclpy; they are read-only, so
a running node never changes a setting under its work, and every attempt to change one is
refused by rclpy and logged here.
"""
from __future__ import annotations

import math

from rcl_interfaces.msg import ParameterDescriptor

FLOATS = "floats"


class ParameterError(ValueError):
    """A parameter's value is refused; the message names the parameter."""

    def __init__(self, name: str, message: str):
        self.name = name
        super().__init__(f"parameter {name}: {message}")


def _kind_name(kind) -> str:
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string",
            FLOATS: "a list of numbers"}[kind]


def check(name: str, value, kind):
    """`value` as `kind` (an int is a float where a float is asked), or ParameterError."""
    ok = False
    if kind is bool:
        ok = isinstance(value, bool)
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif kind is str:
        ok = isinstance(value, str)
    elif kind == FLOATS:
        try:
            items = list(value)
        except TypeError:
            items = None
        ok = (items is not None and not isinstance(value, (str, bytes))
              and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items))
        value = [float(x) for x in items] if ok else value
    if not ok:
        raise ParameterError(name, f"must be {_kind_name(kind)}, got {value!r}")
    return value


def declare(node, table: dict, read_only: bool = True) -> dict:
    """Declare every parameter of `table` on `node`; returns their checked values."""
    values = {}
    for name, (default, kind, text) in table.items():
        descriptor = ParameterDescriptor(description=text, read_only=read_only, dynamic_typing=True)
        node.declare_parameter(name, default, descriptor)
        values[name] = check(name, node.get_parameter(name).value, kind)
    if read_only:
        logger = node.get_logger()

        def refuse(params):
            for p in params:
                logger.warning(f"refused a change of parameter {p.name} to {p.value!r}: the node's parameters "
                               "are read-only (set them at start)")
            return params
        node.add_pre_set_parameters_callback(refuse)
    return values


def finite(name: str, value: float, low: float = -math.inf, what: str = "") -> float:
    if not math.isfinite(value) or value < low:
        raise ParameterError(name, f"must be {what or 'finite'}, got {value!r}")
    return value
