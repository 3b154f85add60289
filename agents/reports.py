"""Report writing of the agent tools: CSV and NPZ files, Markdown and aligned text tables.

The writers every tool shares: :func:`write_csv` (the one CSV writer), :func:`write_npz`,
:func:`markdown_table` and :func:`text_table`, and :func:`mean_std` for a
``mean ± std`` cell. Every file is written atomically (:func:`agents.common.atomic_open`).

Then the paper study's reports built on them: :func:`format_study_table` and
:func:`study_arrays`, its results table and time series (its runs seen through :class:`StudyRun`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

from .common import atomic_open

if TYPE_CHECKING:
    from softsoil_env.studies.study import Trace

FloatArray = npt.NDArray[np.float64]


# --------------------------------------------------------------------------- writers and tables


def write_csv(path: str | Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str], *,
              nan: str = "") -> None:
    """Rows as CSV with the given columns (a missing one written empty), written atomically.

    Args:
        nan: What a float NaN is written as (empty by default).
    """
    with atomic_open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns))
        w.writeheader()
        for r in rows:
            w.writerow({k: (nan if isinstance(r.get(k), float) and math.isnan(r[k]) else r.get(k, ""))
                        for k in columns})


def write_npz(path: str | Path, arrays: Mapping[str, npt.ArrayLike]) -> None:
    """Named arrays as a compressed NPZ file, written atomically."""
    with atomic_open(path, "wb") as fh:
        np.savez_compressed(fh, **{k: np.asarray(v) for k, v in arrays.items()})  # type: ignore[arg-type]


def markdown_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """The lines of a Markdown table: the header, the rule, one line per row of cells."""
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *("| " + " | ".join(r) + " |" for r in rows)]


def text_table(head: Sequence[str], rows: Sequence[Sequence[str]], left: int = 1) -> str:
    """An aligned text table, columns two spaces apart: the first ``left`` left-aligned, the rest right-aligned."""
    widths = [max(len(h), *(len(r[c]) for r in rows)) if rows else len(h) for c, h in enumerate(head)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(v.ljust(wd) if c < left else v.rjust(wd) for c, (v, wd) in enumerate(zip(cells, widths)))

    return "\n".join([line(head), *(line(r) for r in rows)])


def mean_std(mean: float, std: float, scale: float, spec: str) -> str:
    """``mean ± std``, both times ``scale`` in the format ``spec``; ``-`` when the mean is NaN."""
    if math.isnan(mean):
        return "-"
    return f"{mean * scale:{spec}} ± {std * scale:{spec}}"


# --------------------------------------------------------------------------- agents.studies.paper_study


class StudyRun(Protocol):
    """What the paper study's reports read of a run (:class:`agents.studies.paper_study.Run`)."""

    @property
    def terrain(self) -> str:
        """Terrain name."""
        ...

    @property
    def gvw_klb(self) -> float:
        """Gross vehicle weight [klb]."""
        ...

    @property
    def trace(self) -> Trace:
        """The run's time series."""
        ...

    @property
    def summary(self) -> Mapping[str, float]:
        """Averages over the steady window (:meth:`softsoil_env.studies.study.Trace.summary`)."""
        ...


def format_study_table(runs: Sequence[StudyRun]) -> str:
    """The study's results as an aligned text table, one line per run."""
    head = ("terrain", "GVW [klb]", "DP/GVW [-]", "DP [kN]", "speed at end [m/s]", "distance [m]",
            "depth [mm]", "tire defl. [mm]", "slip [%]", "slip, unloaded r [%]", "tractive eff. [-]")
    rows = [(r.terrain, f"{r.gvw_klb:g}", f"{r.summary['dp_over_gvw']:.4f}", f"{r.summary['drawbar_pull_N'] / 1e3:.2f}",
             f"{r.summary['speed_at_end_mps']:.2f}", f"{r.summary['distance_m']:.1f}",
             f"{r.summary['mean_depth_m'] * 1e3:.1f}", f"{r.summary['mean_tire_deflection_m'] * 1e3:.1f}",
             f"{r.summary['mean_slip'] * 100:.2f}", f"{r.summary['mean_slip_unloaded'] * 100:.2f}",
             f"{r.summary['mean_tractive_efficiency']:.3f}") for r in runs]
    return text_table(head, rows)


def study_arrays(runs: Sequence[StudyRun]) -> dict[str, FloatArray]:
    """Every run's trace for :func:`write_npz`: keys ``<terrain>__<gvw>klb__<field>``, the fields of
    :class:`~softsoil_env.studies.study.Trace` (SI units)."""
    arrays: dict[str, FloatArray] = {}
    for r in runs:
        for f in fields(r.trace):
            arrays[f"{r.terrain}__{r.gvw_klb:g}klb__{f.name}"] = np.asarray(getattr(r.trace, f.name))
    return arrays
