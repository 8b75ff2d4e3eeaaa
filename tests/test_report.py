"""The self-contained HTML report: summary, events, figures embedded, nothing external."""

import base64
import dataclasses
import re

import numpy as np
import pytest

from trajik import presets
from trajik.exceptions import InvalidInput
from trajik.models import JointLimits
from trajik.references import Hold, Line, PathReference, Sinusoidal
from trajik.results.plots import plot_errors
from trajik.results.report import render_report, write_report
from trajik.schemes import Scheme
from trajik.tracking import track


def _run(limited):
    arm = presets.puma560_arm()
    if limited:  # q2 may not leave [-5, 5] deg: the line violates it, a "limit" event
        lo, hi = arm.limits.lower.copy(), arm.limits.upper.copy()
        lo[1], hi[1] = np.deg2rad(-5), np.deg2rad(5)
        arm = dataclasses.replace(arm, limits=JointLimits(lo, hi, arm.limits.names))
    p0 = arm.fk(np.zeros(3))[:3, 3]
    ref = Hold(PathReference(Line(p0, p0 + np.array([0.0, 0.1, -0.1])), Sinusoidal(), duration=0.2),
               until=0.3)
    # 5 ms keeps the Euler tracking error below trajik's 1 cm task-error warning
    return track(arm, ref, Scheme("resolved-acceleration", Kp=100.0, Kd=20.0), q0=np.zeros(3),
                 dt=0.005)


@pytest.fixture(scope="module")
def traj_with_events():
    traj = _run(limited=True)
    assert traj.status == "events" and traj.events_of("limit")
    return traj


def test_report_embeds_figures_and_lists_events(tmp_path, traj_with_events):
    png = plot_errors(traj_with_events, tmp_path / "errors.png")
    page = render_report(traj_with_events, title="limited <arm>", figures={"errors": png},
                         scenario="[robot]\npreset = 'puma560_arm'\n")
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    # every image is inline, and decodes to the PNG written
    sources = re.findall(r'src="([^"]+)"', page)
    assert len(sources) == 1 and sources[0].startswith("data:image/png;base64,")
    assert base64.b64decode(sources[0].split(",", 1)[1]) == png.read_bytes()
    # no external asset of any kind
    assert not re.search(r"https?://|<script|<link|@import|url\(", page)
    # summary and events
    assert "limited &lt;arm&gt;" in page and "<arm>" not in page  # escaped
    assert page.count("<td>limit</td>") == len(traj_with_events.events_of("limit"))
    assert f"{traj_with_events.error_norm.max():.4g}" in page
    assert "preset = &#x27;puma560_arm&#x27;" in page


def test_report_of_a_clean_run(tmp_path):
    traj = _run(limited=False)
    assert traj.status == "ok"
    path = write_report(tmp_path / "report.html", traj, title="clean")
    page = path.read_text()
    assert "No events: solved cleanly." in page and 'class="ok">ok<' in page
    assert "<img" not in page


def test_report_never_overwrites_unless_asked(tmp_path, traj_with_events):
    path = write_report(tmp_path / "report.html", traj_with_events, title="a")
    with pytest.raises(InvalidInput, match="exists and would be overwritten"):
        write_report(path, traj_with_events, title="b")
    write_report(path, traj_with_events, title="b", overwrite=True)
    assert "<h1>b " in path.read_text()
