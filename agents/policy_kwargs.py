"""A training config's network settings as data: a typed schema, never an evaluated string.

rl-zoo3 writes ``policy_kwargs`` (and ``normalize``) as Python expressions, e.g.
``"dict(log_std_init=-3.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64],
vf=[64, 64]))"``, and evaluates them. Here such a string is *parsed* (:func:`parse_expression`):
only literals (numbers, ``True``/``False``/``None``, strings), lists and tuples of them,
``dict(key=value, ...)`` or ``{"key": value}`` mappings and an activation written
``nn.<Name>`` are read; anything else (a call, a name, an attribute chain, an operator) is
refused with the key named, and nothing in the string is run. The same settings may be
written as a YAML mapping, with the activation by name (``activation_fn: tanh``).

:func:`policy_kwargs` checks the result against :data:`POLICY_KWARGS` (every key and its
kind) and returns plain data; :func:`to_sb3` turns it into what SB3's policies take (the
activation's class, from the fixed table :data:`ACTIVATIONS`).
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping
from typing import Any

from .common import AgentError

#: Activations a config may name (any case, with or without ``nn.``): the ``torch.nn`` class of each.
ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leakyrelu": "LeakyReLU", "gelu": "GELU",
               "silu": "SiLU", "selu": "SELU", "sigmoid": "Sigmoid", "softplus": "Softplus"}
#: Largest layer width and most layers of a ``net_arch`` (a bound on the network a config can ask for).
MAX_LAYER_WIDTH = 4096
MAX_LAYERS = 16
#: The ``policy_kwargs`` keys a config may set and what each holds.
POLICY_KWARGS = {
    "net_arch": "a list of layer widths, or a mapping of pi / vf / qf to such lists",
    "activation_fn": f"an activation by name, one of {sorted(ACTIVATIONS.values())}",
    "log_std_init": "a number -20..5 (the actions' initial log standard deviation)",
    "ortho_init": "true or false", "squash_output": "true or false", "full_std": "true or false",
    "use_expln": "true or false", "share_features_extractor": "true or false",
    "normalize_images": "true or false",
    "n_critics": "a whole number 1..10 (SAC's critics)",
}
_FLAGS = ("ortho_init", "squash_output", "full_std", "use_expln", "share_features_extractor", "normalize_images")
_ARCH_KEYS = ("pi", "vf", "qf")


def parse_expression(text: str, key: str) -> Any:
    """An rl-zoo3 expression string read as data (see the module doc), or an :class:`AgentError` naming ``key``."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as err:
        raise AgentError(f"{key} = {text!r}: not an expression ({err.msg})") from None
    return _literal(tree.body, text, key)


def _literal(node: ast.AST, text: str, key: str) -> Any:
    """The value of one node of an expression: literals, lists, tuples, mappings and ``nn.<Name>`` only."""
    if isinstance(node, ast.Constant) and (node.value is None or isinstance(node.value, (bool, int, float, str))):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)) \
            and isinstance(node.operand, ast.Constant) and isinstance(node.operand.value, (int, float)) \
            and not isinstance(node.operand.value, bool):
        return -node.operand.value if isinstance(node.op, ast.USub) else node.operand.value
    if isinstance(node, (ast.List, ast.Tuple)):
        return [_literal(e, text, key) for e in node.elts]
    if isinstance(node, ast.Dict) and all(k is not None for k in node.keys):
        out = {}
        for k, v in zip(node.keys, node.values):
            name = _literal(k, text, key)  # type: ignore[arg-type]
            if not isinstance(name, str):
                raise AgentError(f"{key} = {text!r}: mapping key {name!r}: expected a string")
            out[name] = _literal(v, text, key)
        return out
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args \
            and all(kw.arg is not None for kw in node.keywords):
        return {str(kw.arg): _literal(kw.value, text, key) for kw in node.keywords}
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "nn" \
            and node.attr.lower() in ACTIVATIONS:
        return f"nn.{ACTIVATIONS[node.attr.lower()]}"
    shown = ast.get_source_segment(text, node) or type(node).__name__
    raise AgentError(f"{key} = {text!r}: {shown!r} is not data: a config holds numbers, booleans, strings, lists, "
                     f"dict(...) and an activation nn.<Name> of {sorted(ACTIVATIONS.values())}, nothing that runs")


def activation_name(value: Any, key: str) -> str:
    """An activation as its ``torch.nn`` class name (``Tanh``), from ``tanh``, ``Tanh`` or ``nn.Tanh``."""
    name = value.removeprefix("nn.").lower() if isinstance(value, str) else None
    if name not in ACTIVATIONS:
        raise AgentError(f"{key}.activation_fn = {value!r}: expected an activation by name, one of "
                         f"{sorted(ACTIVATIONS.values())}")
    return ACTIVATIONS[name]


def _layers(value: Any, key: str) -> list[int]:
    ok = isinstance(value, (list, tuple)) and len(value) <= MAX_LAYERS and all(
        isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= MAX_LAYER_WIDTH for w in value)
    if not ok:
        raise AgentError(f"{key} = {value!r}: expected a list of at most {MAX_LAYERS} layer widths, whole numbers "
                         f"1..{MAX_LAYER_WIDTH}")
    return [int(w) for w in value]


def policy_kwargs(value: Any, key: str) -> dict[str, Any]:
    """``policy_kwargs`` (an rl-zoo3 expression string or a mapping) checked into plain data:
    the :data:`POLICY_KWARGS` keys, the activation by its class name.

    Raises:
        AgentError: not data, an unknown key or a value of the wrong kind (the key and the value named).
    """
    data = parse_expression(value, key) if isinstance(value, str) else value
    if not isinstance(data, Mapping):
        raise AgentError(f"{key} = {value!r}: expected a mapping (dict(...)) of {sorted(POLICY_KWARGS)}")
    out: dict[str, Any] = {}
    for k, v in data.items():
        at = f"{key}.{k}"
        if k not in POLICY_KWARGS:
            raise AgentError(f"{at} (value {v!r}): unknown key; expected any of {sorted(POLICY_KWARGS)}")
        if k == "net_arch":
            out[k] = {a: _layers(w, f"{at}.{a}") for a, w in _arch_items(v, at)} if isinstance(v, Mapping) \
                else _layers(v, at)
        elif k == "activation_fn":
            out[k] = activation_name(v, key)
        elif k == "log_std_init":
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and -20 <= v <= 5):
                raise AgentError(f"{at} = {v!r}: expected {POLICY_KWARGS[k]}")
            out[k] = float(v)
        elif k == "n_critics":
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 10:
                raise AgentError(f"{at} = {v!r}: expected {POLICY_KWARGS[k]}")
            out[k] = int(v)
        else:
            if not isinstance(v, bool):
                raise AgentError(f"{at} = {v!r}: expected true or false")
            out[k] = v
    return out


def _arch_items(value: Mapping[Any, Any], key: str) -> list[tuple[str, Any]]:
    bad = [k for k in value if k not in _ARCH_KEYS]
    if bad or not value:
        raise AgentError(f"{key} = {dict(value)!r}: expected a mapping of {list(_ARCH_KEYS)} to layer widths")
    return [(str(k), v) for k, v in value.items()]


def to_sb3(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Checked :func:`policy_kwargs` as SB3's policies take them: the activation as its ``torch.nn`` class."""
    from torch import nn

    out = dict(kwargs)
    if "activation_fn" in out:
        out["activation_fn"] = getattr(nn, out["activation_fn"])
    if isinstance(out.get("net_arch"), Mapping):
        out["net_arch"] = {k: list(v) for k, v in out["net_arch"].items()}
    return out


def from_saved(fields: Mapping[str, Any], key: str) -> dict[str, Any]:
    """A saved model's ``policy_kwargs`` from the readable fields SB3 writes beside its pickle (an activation
    as ``"<class 'torch.nn.modules.activation.Tanh'>"``), checked as a config's (:func:`policy_kwargs`)."""
    data: dict[str, Any] = {}
    for k, v in fields.items():
        if k.startswith(":"):
            continue
        if k == "activation_fn" and isinstance(v, str) and v.startswith("<class 'torch.nn.modules.activation."):
            v = v.removeprefix("<class 'torch.nn.modules.activation.").removesuffix("'>")
        data[k] = v
    return policy_kwargs(data, key)
