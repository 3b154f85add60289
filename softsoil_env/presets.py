"""List the shipped presets with their parameters: ``python -m softsoil_env.presets [KIND] [NAME ...]``.

Without arguments: every terrain preset as a table (one column per terrain, one row per
key, with its unit), then the names of the other kinds' presets. ``KIND`` (``terrains``,
``tires``, ``vehicles``, ``scenarios``, ``randomisation``) lists that kind's presets key by
key; names after it keep only those. The values are the files' own, in the units their
keys name (converted to SI when loaded); :func:`softsoil_env.config.describe_presets`
returns them as dicts.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from . import config
from .cli import ToolParser
from .params import ParameterError


def _value(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def terrain_table(names: Sequence[str] | None = None) -> str:
    """The terrain presets (all, or ``names``) as a plain-text table: a row per key with its
    unit (:data:`~softsoil_env.config.TERRAIN_KEYS`), a column per terrain."""
    presets = config.describe_presets("terrains")
    chosen = list(presets) if not names else list(names)
    unknown = [n for n in chosen if n not in presets]
    if unknown:
        raise ParameterError(f"terrain preset(s) {unknown}: expected any of {list(presets)}")
    rows = [["key", "unit", *chosen]]
    for key, (unit, _) in config.TERRAIN_KEYS.items():
        if key in ("name", "description"):
            continue
        rows.append([key, unit or "-", *(_value(presets[n].get(key, "")) for n in chosen)])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    meanings = [f"  {key}: {what}" for key, (_, what) in config.TERRAIN_KEYS.items()]
    return "\n".join([*lines, "", "keys:", *meanings])


def kind_listing(kind: str, names: Sequence[str] | None = None) -> str:
    """One kind's presets (all, or ``names``), key by key as their files give them."""
    presets = config.describe_presets(kind)
    chosen = list(presets) if not names else list(names)
    unknown = [n for n in chosen if n not in presets]
    if unknown:
        raise ParameterError(f"{kind} preset(s) {unknown}: expected any of {list(presets)}")
    out: list[str] = []
    for name in chosen:
        out.append(f"{name} ({config.preset_path(kind, name)})")
        out.extend(f"  {key}: {_value(v)}" for key, v in presets[name].items())
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    """The command line: print the presets; 2 on an unknown kind or name."""
    ap = ToolParser(prog="python -m softsoil_env.presets", description=__doc__.splitlines()[0])
    ap.add_argument("kind", nargs="?", choices=config.PRESET_KINDS, help="one kind of preset (default: overview)")
    ap.add_argument("names", nargs="*", help="only these presets of the kind")
    ap.add_argument("--path", metavar="KIND/NAME", help="print the file of a shipped config (zoo/ppo, "
                    "agents/ppo_dry_sand, terrains/dry_sand, ...) and exit")
    args = ap.parse_args(argv)
    try:
        if args.path is not None:
            print(config.shipped_file(args.path))
        elif args.kind is None:
            text = ["terrains (terrain=NAME on every id):", terrain_table(), ""]
            text += [f"{kind}: {', '.join(config.list_presets(kind))}" for kind in config.PRESET_KINDS[1:]]
            print("\n".join(text))
        elif args.kind == "terrains":
            print(terrain_table(args.names))
        else:
            print(kind_listing(args.kind, args.names))
    except ParameterError as err:
        print(f"presets: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
