"""``reactionless report``: the page's content, its self-containment, and a real browser.

The browser tests open the report in headless Chromium (Debian's ``chromium``, which
``.ci/run`` installs) and check that it loads with no console message at all (no script
error, no blocked resource) and that every image decodes to a non-zero size; they skip
only when chromium is not installed. A copy of the page gets a small probe script (the
report itself has none) that writes each image's natural size into the DOM on ``load``;
``--dump-dom`` returns it.
"""

import base64
import html
import io
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from reactionless.cli import main
from reactionless.plots import PAPER_FIGURES, paper_figures
from reactionless.report import REPORT_FILE, ReportError, build_report, report_kind, write_report
from reactionless.report.markup import CONTENT_SECURITY_POLICY, esc, page
from reactionless.scenario import Scenario, write_run

Q0 = [-1.3, 2.9, 2.6]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
STRATEGIES = ("hdc", "task_space", "hybrid", "gjm")
#: Text with markup in it, planted in the outputs: it must come out escaped.
HOSTILE = '<script>alert("x")</script> & <b>bold</b>'


def _chromium() -> str | None:
    found = shutil.which("chromium")
    if found:
        return found
    return "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None


CHROMIUM = _chromium()
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium is not installed (.ci/run installs Debian's chromium: "
    "apt-get install chromium); the headless-browser checks need it",
)


# ---------------------------------------------------------------------- outputs to report on
def _scenario(q_final, duration=2.0) -> Scenario:
    return Scenario.from_dict(
        {
            "model": {"builtin": "paper-planar3"},
            "initial": {"q": Q0},
            "strategy": {"kind": "joint-trajectory", "q_final": q_final, "duration": duration,
                         "profile": "cycloidal", "tracking": "pd"},
            "control": {"kp": 49.0, "kd": 14.0},
            "simulation": {"duration": duration, "output_dt": 0.05},
        },
        source="test_report",
    )


def _short_run(q_final, **series):
    scenario = _scenario(q_final)
    result = scenario.run()
    if series:
        n = len(result.t)
        result = result.with_(series={**result.series, **{k: f(n) for k, f in series.items()}})
    return scenario, result


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A real run directory, as ``reactionless run`` writes it."""
    scenario, result = _short_run([-0.9, 2.3, 2.1])
    return write_run(result, scenario, tmp_path_factory.mktemp("run") / "run")


def _claims():
    def check(text, holds, **numbers):
        return {"check": text, "holds": holds, "numbers": numbers}

    return {
        "1_hdc": {"text": "HDC gets near the target but cannot always reach it.", "holds": True,
                  "checks": [check("does not capture the target", True, captured=False,
                                   min_position_error_m=0.3321)]},
        "2_task_space": {"text": "Task space runs into a singularity (S -> 0) at about 25 s.",
                         "holds": False,
                         "checks": [check("stops singular", True, status="singular"),
                                    check("at about 25 s (within 5 s)", False,
                                          singular_time_s=12.75, paper_time_s=25.0)]},
        "3_hybrid": {"text": f"The hybrid reaches the target. {HOSTILE}", "holds": True,
                     "checks": [check("captures the target", True, capture_time_s=18.74,
                                      ratio=0.3959)]},
        "4_gjm": {"text": "GJM reaches the target but rotates the base.", "holds": True,
                  "checks": [check("rotates the base at least 10x more than the hybrid", True,
                                   gjm_base_attitude_change_rad=0.1578, ratio=25.03)]},
    }


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory):
    """A paper output laid out as ``reactionless paper`` writes it, from short stand-in runs.

    ``fig04`` is left out (as if deleted) so the report has to draw it from ``hdc/``.
    """
    out = tmp_path_factory.mktemp("paper") / "paper"
    s_series = {"singularity_index": lambda n: np.linspace(40.0, 6.0, n)}
    finals = {"hdc": [-0.9, 2.3, 2.1], "task_space": [-1.0, 2.2, 1.8],
              "hybrid": [-0.7, 2.4, 2.0], "gjm": [-1.1, 2.6, 2.3]}
    results = {}
    for key in STRATEGIES:
        scenario, result = _short_run(finals[key], **(s_series if key != "gjm" else {}))
        write_run(result, scenario, out / key)
        results[key] = result
    paper_figures(results, out)
    (out / "fig04_hdc_torques.png").unlink()
    doc = {key: results[key].metrics for key in STRATEGIES}
    doc["claims"] = _claims()
    doc["settings"] = {"model": "paper-planar3", "start_q_rad": Q0, "target_m": [2.8, -0.5],
                       "our_parameters": {"primitive_speed": 0.4},
                       "integrator": {"method": "dop853", "rtol": 1e-10, "atol": 1e-10}}
    doc["wall_time_s"] = 3.5
    doc["versions"] = {"reactionless": "0.1.0"}
    (out / "metrics.json").write_text(json.dumps(doc, indent=2))
    (out / "summary.md").write_text("# summary\n")
    return out


@pytest.fixture(scope="module")
def run_html(run_dir):
    return build_report(run_dir)


@pytest.fixture(scope="module")
def paper_html(paper_dir):
    return build_report(paper_dir)


def _copy(src: Path, tmp_path: Path, name: str = "copy") -> Path:
    dst = tmp_path / name
    shutil.copytree(src, dst)
    (dst / REPORT_FILE).unlink(missing_ok=True)
    return dst


def _gif(path: Path) -> None:
    frames = [Image.new("RGB", (48, 32), c) for c in ((200, 30, 30), (30, 30, 200))]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=100, loop=0)


def _images(text: str) -> list[tuple[str, bytes]]:
    """(mime type, decoded bytes) of every <img> of the page."""
    out = []
    for src in re.findall(r'<img [^>]*src="([^"]*)"', text):
        match = re.fullmatch(r"data:(image/[a-z]+);base64,([A-Za-z0-9+/=]+)", src)
        assert match, f"not an embedded image: {src[:60]}"
        out.append((match.group(1), base64.b64decode(match.group(2), validate=True)))
    return out


# ---------------------------------------------------------------------- the page, as text
def test_run_report_content(run_dir, run_html):
    text = run_html
    assert text.startswith("<!DOCTYPE html>")
    assert "Run report: joint-trajectory on paper-planar3" in text
    metrics = json.loads((run_dir / "metrics.json").read_text())
    # the metrics, by their keys and values
    for key in ("max_abs_torque_nm", "base_attitude_change_rad", "momentum_drift_rel"):
        assert f"<td>{key}</td>" in text
    assert f"{metrics['max_abs_torque_nm']:.4g} N m" in text
    assert f"{metrics['samples']}" in text
    # the provenance: integrator, tolerances, strategy parameters, versions
    for shown in ("integrator.method", "dop853", "integrator.rtol", "strategy.q_final",
                  "control.kp", "model_sha256", metrics["settings"]["model_sha256"],
                  "pinocchio " + metrics["versions"]["pinocchio"]):
        assert esc(shown) in text
    # the resolved scenario as a code block, escaped
    toml = (run_dir / "scenario.resolved.toml").read_text()
    assert f'<code class="language-toml">{esc(toml)}</code>' in text
    # the figures, drawn from trajectory.csv: path, joints, torques, base angular velocity
    images = _images(text)
    assert len(images) == 4
    assert all(mime == "image/png" and data.startswith(PNG_SIGNATURE) for mime, data in images)
    for caption in ("End-effector and base-CoM paths", "Joint torques", "Base angular velocity"):
        assert caption in text
    assert "Animation" not in text  # nothing to embed


def test_run_report_draws_singularity_and_primitives_when_recorded(tmp_path):
    scenario, result = _short_run(
        [-0.9, 2.3, 2.1],
        singularity_index=lambda n: np.linspace(30.0, 8.0, n),
        primitive=lambda n: np.resize([1, -2, 3], n),
    )
    folder = write_run(result, scenario, tmp_path / "run")
    text = build_report(folder)
    assert len(_images(text)) == 6
    assert "Singularity index S, eq. (18)" in text and "Active HDC primitive" in text


def test_paper_report_content(paper_dir, paper_html):
    text = paper_html
    assert "the paper&#x27;s experiments" in text
    assert "claims holding: 3/4" in text
    for key in ("1_hdc", "2_task_space", "3_hybrid", "4_gjm"):
        assert f'id="claim-{key}"' in text
    for heading in ("Claim 1: HDC", "Claim 2: task space", "Claim 3: hybrid", "Claim 4: GJM"):
        assert heading in text
    card = text[text.index('id="claim-2_task_space"'):text.index('id="claim-3_hybrid"')]
    assert "does not hold" in card and "holds" in card
    assert "singular_time_s = 12.75 s" in card and "paper_time_s = 25 s" in card
    assert "gjm_base_attitude_change_rad = 0.1578 rad (9.041 deg)" in text
    assert "ratio = 25.03" in text
    # the summary table: one column per strategy, radians shown in degrees
    summary = text[text.index('id="summary"'):text.index('id="figures"')]
    for column in ("HDC", "task space", "hybrid", "GJM"):
        assert f'<th scope="col">{column}</th>' in summary
    doc = json.loads((paper_dir / "metrics.json").read_text())
    assert "base attitude change [deg]" in summary
    assert f"{np.degrees(doc['gjm']['base_attitude_change_rad']):.4g}" in summary
    # every figure: the comparison, figs 2-13 (fig04 drawn from hdc/), all PNG
    images = _images(text)
    assert len(images) == 1 + len(PAPER_FIGURES)
    assert all(data.startswith(PNG_SIGNATURE) for _, data in images)
    for spec in PAPER_FIGURES:
        assert esc(spec.caption) in text
    # each run folded with its resolved scenario
    for key in STRATEGIES:
        assert f'id="run-{key}"' in text
    assert text.count('<code class="language-toml">') == len(STRATEGIES)
    assert "our_parameters.primitive_speed" in text


def test_text_from_the_outputs_is_escaped(paper_html, run_dir, tmp_path):
    text = paper_html
    assert HOSTILE not in text and esc(HOSTILE) in text
    folder = _copy(run_dir, tmp_path)
    metrics = json.loads((folder / "metrics.json").read_text())
    metrics["message"] = HOSTILE
    (folder / "metrics.json").write_text(json.dumps(metrics))
    text = build_report(folder)
    assert HOSTILE not in text and esc(HOSTILE) in text
    assert "<script" not in text.lower()


@pytest.mark.parametrize("which", ["run", "paper"])
def test_the_page_is_self_contained(which, run_html, paper_html):
    text = run_html if which == "run" else paper_html
    attributes = re.findall(r'\b(?:src|href)\s*=\s*"([^"]*)"', text)
    assert attributes
    assert all(a.startswith(("data:image/", "#")) for a in attributes), [
        a[:40] for a in attributes if not a.startswith(("data:image/", "#"))]
    assert not re.search(r'\b(?:src|href)\s*=\s*["\']?\s*https?://', text)
    lowered = text.lower()
    for forbidden in ("<script", "<link", "<iframe", "@import", "url("):
        assert forbidden not in lowered
    assert esc(CONTENT_SECURITY_POLICY) in text


def test_animations_are_embedded(run_dir, paper_dir, tmp_path):
    folder = _copy(run_dir, tmp_path, "run")
    _gif(folder / "animation.gif")
    text = build_report(folder)
    assert "Animation" in text
    gifs = [data for mime, data in _images(text) if mime == "image/gif"]
    assert gifs == [(folder / "animation.gif").read_bytes()]
    paper = _copy(paper_dir, tmp_path, "paper")
    _gif(paper / "hybrid" / "animation.gif")
    _gif(paper / "animation-hdc-vs-hybrid.gif")
    text = build_report(paper)
    assert "hybrid: hybrid/animation.gif" in text and "animation-hdc-vs-hybrid.gif" in text
    assert sum(mime == "image/gif" for mime, _ in _images(text)) == 2


def test_a_file_that_is_not_a_gif_is_not_embedded(run_dir, tmp_path):
    folder = _copy(run_dir, tmp_path)
    (folder / "animation.gif").write_text("not a gif")
    assert "image/gif" not in build_report(folder)


def test_missing_paper_figures_are_drawn_from_the_runs(paper_dir, tmp_path):
    paper = _copy(paper_dir, tmp_path)
    (paper / "fig_comparison.png").unlink()  # fig04 is missing already
    (paper / "fig13_hybrid_singularity.png").write_text("not a png")
    images = _images(build_report(paper))
    assert len(images) == 1 + len(PAPER_FIGURES)
    assert all(data.startswith(PNG_SIGNATURE) for _, data in images)


# ---------------------------------------------------------------------- writing and errors
def test_write_report_replaces_and_leaves_no_temporary_file(run_dir, tmp_path):
    folder = _copy(run_dir, tmp_path)
    (folder / REPORT_FILE).write_text("old")
    path = write_report(folder)
    assert path == (folder / REPORT_FILE).resolve()
    assert path.read_text().startswith("<!DOCTYPE html>")
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        ["metrics.json", "scenario.resolved.toml", "trajectory.csv", REPORT_FILE])


def test_report_kind(run_dir, paper_dir):
    assert report_kind(run_dir) == "run"
    assert report_kind(paper_dir) == "paper"
    assert report_kind(paper_dir / "hybrid") == "run"


def _bad_dirs(tmp_path: Path, run_dir: Path) -> dict[str, Path]:
    out = {"missing": tmp_path / "nowhere", "empty": tmp_path / "empty"}
    out["empty"].mkdir()
    out["file"] = tmp_path / "file.txt"
    out["file"].write_text("x")
    out["metrics only"] = tmp_path / "metrics-only"
    out["metrics only"].mkdir()
    shutil.copy(run_dir / "metrics.json", out["metrics only"] / "metrics.json")
    out["broken json"] = _copy(run_dir, tmp_path, "broken-json")
    (out["broken json"] / "metrics.json").write_text("{not json")
    out["broken csv"] = _copy(run_dir, tmp_path, "broken-csv")
    (out["broken csv"] / "trajectory.csv").write_text("t,q1\n0,1\n")
    return out


def test_bad_directories_are_refused(run_dir, tmp_path):
    for name, folder in _bad_dirs(tmp_path, run_dir).items():
        with pytest.raises(ReportError if name != "broken csv" else Exception):
            write_report(folder)


def test_cli_report(run_dir, tmp_path, capsys):
    folder = _copy(run_dir, tmp_path)
    assert main(["report", str(folder)]) == 0
    assert f"report: {(folder / REPORT_FILE).resolve()}" in capsys.readouterr().out
    assert (folder / REPORT_FILE).is_file()


def test_cli_report_errors_are_one_line_and_write_nothing(run_dir, tmp_path, capsys):
    for name, folder in _bad_dirs(tmp_path, run_dir).items():
        before = sorted(p.name for p in folder.iterdir()) if folder.is_dir() else None
        assert main(["report", str(folder)]) == 2, name
        err = capsys.readouterr().err
        assert err.startswith("reactionless: error: ") and err.count("\n") == 1, (name, err)
        after = sorted(p.name for p in folder.iterdir()) if folder.is_dir() else None
        assert after == before, name  # no report.html, no temporary file
    assert "no such directory" in main_error(["report", str(tmp_path / "nowhere")], capsys)
    assert "not a run or paper output" in main_error(["report", str(tmp_path / "empty")],
                                                     capsys)


def main_error(argv, capsys) -> str:
    assert main(argv) == 2
    return capsys.readouterr().err


def test_cli_run_with_report(tmp_path, capsys):
    path = tmp_path / "scenario.toml"
    path.write_text(_scenario([-0.9, 2.3, 2.1], duration=1.0).to_toml())
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--report"]) == 0
    assert "report: " in capsys.readouterr().out
    assert (out / REPORT_FILE).read_text().startswith("<!DOCTYPE html>")


# ---------------------------------------------------------------------- in a real browser
_PROBE = """
<script>
console.log("report-probe: parsed");
window.addEventListener("load", function () {
  var rows = [];
  for (const img of document.images) {
    rows.push([img.naturalWidth, img.naturalHeight, img.complete, img.alt].join("\\t"));
  }
  var pre = document.createElement("pre");
  pre.id = "report-probe";
  pre.textContent = rows.join("\\n");
  document.body.appendChild(pre);
  console.log("report-probe: " + document.images.length + " images");
});
</script>
"""

CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--enable-logging=stderr", "--v=0", "--host-resolver-rules=MAP * ~NOTFOUND",
)


def _run_chromium(url: str, profile: Path, *extra: str) -> subprocess.CompletedProcess:
    cmd = [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *extra, url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False)


def browser_check(report: Path, work: Path) -> dict:
    """Open ``report`` (with the probe) in headless Chromium.

    Returns the images (natural width, height, complete, alt), the console lines of the
    probe, and every other console line (there should be none).
    """
    text = report.read_text(encoding="utf-8")
    policy = esc(CONTENT_SECURITY_POLICY)
    assert text.count(policy) == 1
    probed = text.replace(policy, policy + esc("; script-src 'unsafe-inline'"))
    probed = probed.replace("</body>", _PROBE + "</body>")
    page_path = work / "probed.html"
    page_path.write_text(probed, encoding="utf-8")
    done = _run_chromium(page_path.as_uri(), work / "profile", "--dump-dom")
    assert done.returncode == 0, done.stderr[-2000:]
    match = re.search(r'<pre id="report-probe">(.*?)</pre>', done.stdout, re.S)
    assert match, "the probe did not run: " + done.stderr[-2000:]
    images = []
    for row in html.unescape(match.group(1)).splitlines():
        width, height, complete, alt = row.split("\t", 3)
        images.append((int(width), int(height), complete == "true", alt))
    console = [line for line in done.stderr.splitlines() if ":CONSOLE" in line]
    probe = [line for line in console if "report-probe:" in line]
    problems = [line for line in console if "report-probe:" not in line]
    problems += [line for line in done.stderr.splitlines()
                 if "Uncaught" in line and line not in problems]
    return {"images": images, "probe": probe, "problems": problems}


def _assert_loads_cleanly(report: Path, work: Path, n_images: int) -> None:
    check = browser_check(report, work)
    assert len(check["probe"]) == 2, "console logging did not reach stderr"
    assert check["problems"] == []
    assert len(check["images"]) == n_images
    for width, height, complete, alt in check["images"]:
        assert complete and width > 0 and height > 0, f"image '{alt}' did not decode"


def _screenshot(report: Path, work: Path, height: int = 2400) -> Image.Image:
    shot = work / "screenshot.png"
    done = _run_chromium(report.as_uri(), work / "profile-shot", "--hide-scrollbars",
                         f"--window-size=1280,{height}", f"--screenshot={shot}")
    assert done.returncode == 0 and shot.is_file(), done.stderr[-2000:]
    console = [line for line in done.stderr.splitlines() if ":CONSOLE" in line]
    assert console == []
    return Image.open(shot).convert("RGB")


def _assert_not_blank(image: Image.Image) -> None:
    pixels = np.asarray(image, dtype=np.int32)
    non_white = np.any(pixels < 235, axis=2).mean()
    # distinct colours, each RGB packed into one int (np.unique(axis=0) on millions of rows
    # took 15-20 s)
    packed = (pixels[..., 0] << 16) | (pixels[..., 1] << 8) | pixels[..., 2]
    colours = np.count_nonzero(np.bincount(packed.ravel(), minlength=1 << 24))
    assert non_white > 0.05 and colours > 100, (non_white, colours)


@needs_chromium
def test_browser_run_report(run_dir, tmp_path):
    folder = _copy(run_dir, tmp_path, "run")
    _gif(folder / "animation.gif")
    report = write_report(folder)
    _assert_loads_cleanly(report, tmp_path, n_images=5)
    _assert_not_blank(_screenshot(report, tmp_path))


@needs_chromium
def test_browser_paper_report(paper_html, tmp_path):
    report = tmp_path / REPORT_FILE
    report.write_text(paper_html, encoding="utf-8")
    _assert_loads_cleanly(report, tmp_path, n_images=1 + len(PAPER_FIGURES))
    _assert_not_blank(_screenshot(report, tmp_path, height=3000))


@needs_chromium
def test_browser_check_catches_broken_pages(tmp_path):
    """The check is not vacuous: a broken image, a remote one and a script error show."""
    good = io.BytesIO()
    Image.new("RGB", (40, 30), (10, 120, 200)).save(good, format="PNG")
    good_src = "data:image/png;base64," + base64.b64encode(good.getvalue()).decode()
    body = (f'<img src="{good_src}" alt="good">'
            '<img src="data:image/png;base64,AAAA" alt="broken">'
            '<img src="https://example.invalid/x.png" alt="remote">')
    bad = tmp_path / "bad.html"
    bad.write_text(page("bad", [], [("x", "x", body)]).replace(
        "</body>", "<script>undefinedFunction();</script></body>"))
    check = browser_check(bad, tmp_path)
    sizes = {alt: (w, h) for w, h, _, alt in check["images"]}
    assert sizes["good"] == (40, 30)
    assert sizes["broken"] == (0, 0) and sizes["remote"] == (0, 0)
    problems = "\n".join(check["problems"])
    assert "Uncaught" in problems and "Content Security Policy" in problems


@pytest.mark.slow
@needs_chromium
def test_browser_real_paper_report(tmp_path, capsys):
    """End to end: ``reactionless paper --report`` (about 20-30 s), then the browser."""
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--report", "--quiet"]) == 0
    report = out / REPORT_FILE
    text = report.read_text()
    doc = json.loads((out / "metrics.json").read_text())
    for key, claim in doc["claims"].items():
        card = text[text.index(f'id="claim-{key}"'):]
        card = card[:card.index("</div>\n") if "</div>\n" in card else len(card)]
        assert ("does not hold" if not claim["holds"] else "holds") in card
        for check in claim["checks"]:
            assert esc(check["check"]) in text
    assert f"{doc['hybrid']['capture_time_s']:.4g}" in text
    _assert_loads_cleanly(report, tmp_path, n_images=1 + len(PAPER_FIGURES))


@pytest.mark.parametrize("key, name, unit", [
    ("impact_relative_speed_m_s", "impact relative speed", "m/s"),
    ("weld_impulse_ns", "weld impulse", "N s"),
    ("weld_moment_impulse_nms", "weld moment impulse", "N m s"),
    ("weld_energy_loss_j", "weld energy loss", "J"),
    ("target_mass_kg", "target mass", "kg"),
    ("target_inertia_kg_m2", "target inertia", "kg m^2"),
    ("absorb_settle_time_s", "absorb settle time", "s"),
    ("locked_angular_velocity_rad_s", "locked angular velocity", "rad/s"),
])
def test_a_metric_the_table_does_not_know_is_named_by_its_unit_suffix(key, name, unit):
    from reactionless.report.values import metric_name

    assert metric_name(key) == (name, unit)
