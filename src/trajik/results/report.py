"""A self-contained HTML report of a run: summary table, events, figures embedded as base64.

The page references no external file, script, font or style sheet: it opens in any browser, can be
mailed as one attachment, and stays readable when the run directory moves.
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from trajik.results.trajectory import JointTrajectory, guard_path

__all__ = ["render_report", "render_table_report", "write_report", "write_table_report"]

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 60em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left;
         font-variant-numeric: tabular-nums; }
th { background: #f3f3f3; }
.ok { color: #1a7f37; font-weight: bold; } .bad { color: #b42318; font-weight: bold; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
"""


def _fmt(value: Any) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "–" if not np.isfinite(value) else f"{value:.4g}"
    if isinstance(value, Mapping):
        return ", ".join(f"{k} {_fmt(v)}" for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return ", ".join(_fmt(v) for v in value)
    return str(value)


def _rows(rows: list[tuple[str, Any]]) -> str:
    return "\n".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(_fmt(v))}</td></tr>"
                     for k, v in rows)


def _summary_rows(traj: JointTrajectory, summary: Mapping[str, Any]) -> list[tuple[str, Any]]:
    info = traj.info
    scheme = info.get("scheme") or {}
    task = info.get("task") or {}
    timings = summary.get("timings", info.get("timings", {}))
    rows: list[tuple[str, Any]] = [("status", traj.status)]
    optional: list[tuple[str, Any]] = [
        ("method", summary.get("method")),
        ("robot", info.get("chain")),
        ("task", f"{task.get('name', '')} ({_fmt(task.get('coordinates', []))})" if task
         else None),
        ("scheme", f"{scheme.get('equation', '')}, inverse {scheme.get('inverse', '')}"
         if scheme else None),
        ("integrator", info.get("integrator")),
        ("dt [s]", info.get("dt")),
    ]
    rows += [(k, v) for k, v in optional if v not in (None, "")]
    rows += [
        ("samples, span [s]", f"{len(traj.t)}, {traj.t[0]:.4g} … {traj.t[-1]:.4g}"),
        ("max ||e||", summary.get("max_task_error")),
        ("final ||e||", summary.get("final_task_error")),
        ("max ||edot||", summary.get("max_task_error_rate")),
        ("min sigma(J)", summary.get("min_sigma")),
        ("max |qd| [rad/s, m/s]", summary.get("max_joint_speed")),
        ("min limit slack [rad, m]", summary.get("min_limit_slack")),
        ("timings [s, µs]", timings),
        ("trajik", summary.get("trajik_version", info.get("trajik_version"))),
    ]
    return rows


def _events(traj: JointTrajectory) -> str:
    if not traj.events:
        return "<p class=\"ok\">No events: solved cleanly.</p>"
    head = "<tr><th>kind</th><th>t [s]</th><th>samples</th><th>value</th><th>message</th></tr>"
    body = "\n".join(
        f"<tr><td>{html.escape(ev.kind)}</td><td>{ev.t_start:.4g} … {ev.t_end:.4g}</td>"
        f"<td>{ev.index_start} … {ev.index_end}</td><td>{html.escape(_fmt(ev.value))}</td>"
        f"<td>{html.escape(ev.message)}</td></tr>" for ev in traj.events)
    return f"<table>{head}\n{body}</table>"


def _figure(name: str, path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f"<figure><img alt=\"{html.escape(name)}\" src=\"data:image/png;base64,{data}\">"
            f"<figcaption>{html.escape(name)}</figcaption></figure>")


def render_report(traj: JointTrajectory, *, title: str,
                  figures: Mapping[str, str | Path] | None = None,
                  summary: Mapping[str, Any] | None = None,
                  scenario: Mapping[str, Any] | str | None = None,
                  description: str = "") -> str:
    """The report of one run as an HTML document.

    Parameters
    ----------
    traj : JointTrajectory
    title : str
        Heading, e.g. the scenario name.
    figures : mapping of str to path, optional
        Caption -> PNG file, embedded as base64 in that order.
    summary : mapping, optional
        :meth:`JointTrajectory.summary` with extras (``timings``); computed when omitted.
    scenario : mapping or str, optional
        The scenario, shown at the end: its TOML text, or the parsed document as JSON.
    description : str, optional
        A paragraph under the title.

    Returns
    -------
    str
        A complete HTML5 page without external references.
    """
    summary = dict(traj.summary()) if summary is None else dict(summary)
    status_class = "ok" if traj.status == "ok" else "bad"
    parts = [
        "<!DOCTYPE html>",
        "<html lang=\"en\"><head><meta charset=\"utf-8\">",
        f"<title>{html.escape(title)} · trajik</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)} <span class=\"{status_class}\">{html.escape(traj.status)}"
        "</span></h1>",
    ]
    if description:
        parts.append(f"<p>{html.escape(description)}</p>")
    parts += ["<h2>Summary</h2>", f"<table>{_rows(_summary_rows(traj, summary))}</table>",
              "<h2>Events</h2>", _events(traj)]
    if figures:
        parts.append("<h2>Figures</h2>")
        parts += [_figure(name, Path(p)) for name, p in figures.items()]
    if scenario is not None:
        text = scenario if isinstance(scenario, str) else json.dumps(scenario, indent=2,
                                                                     default=str)
        parts += ["<h2>Scenario</h2>", f"<pre>{html.escape(text)}</pre>"]
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_report(path: str | Path, traj: JointTrajectory, *, title: str,
                 figures: Mapping[str, str | Path] | None = None,
                 summary: Mapping[str, Any] | None = None,
                 scenario: Mapping[str, Any] | str | None = None, description: str = "",
                 overwrite: bool = False) -> Path:
    """Write :func:`render_report` to ``path`` (refusing to replace a file unless ``overwrite``).

    Returns
    -------
    Path
        The report written.
    """
    p = guard_path(path, overwrite)
    p.write_text(render_report(traj, title=title, figures=figures, summary=summary,
                               scenario=scenario, description=description), encoding="utf-8")
    return p


def render_table_report(*, title: str, columns: Sequence[str], rows: Sequence[Sequence[Any]],
                        links: Mapping[int, str] | None = None) -> str:
    """A one-table HTML page (a batch's summary: one row per run), self-contained.

    Parameters
    ----------
    title : str
    columns : sequence of str
        Header cells.
    rows : sequence of sequences
        One row per line; cells formatted as in :func:`render_report`.
    links : mapping of int to str, optional
        Row index -> a URL (relative) that row's first cell links to (a run's report).

    Returns
    -------
    str

    Examples
    --------
    >>> page = render_table_report(title="batch", columns=["name", "status"],
    ...                            rows=[["a", "ok"], ["b", "failed"]], links={0: "a/report.html"})
    >>> '<a href="a/report.html">a</a>' in page, page.count("<tr>")
    (True, 3)
    """
    links = links or {}
    head = "<tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in columns) + "</tr>"
    body = []
    for i, row in enumerate(rows):
        cells = [html.escape(_fmt(v)) for v in row]
        if i in links and cells:
            cells[0] = f"<a href=\"{html.escape(links[i])}\">{cells[0]}</a>"
        body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    return "\n".join([
        "<!DOCTYPE html>",
        "<html lang=\"en\"><head><meta charset=\"utf-8\">",
        f"<title>{html.escape(title)} · trajik</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<table>{head}", *body, "</table>",
        "</body></html>"]) + "\n"


def write_table_report(path: str | Path, *, title: str, columns: Sequence[str],
                       rows: Sequence[Sequence[Any]], links: Mapping[int, str] | None = None,
                       overwrite: bool = False) -> Path:
    """Write :func:`render_table_report` to ``path`` (replacing a file only if ``overwrite``).

    Returns
    -------
    Path
    """
    p = guard_path(path, overwrite)
    p.write_text(render_table_report(title=title, columns=columns, rows=rows, links=links),
                 encoding="utf-8")
    return p
