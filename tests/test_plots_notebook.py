"""Plots from the API in a notebook: ``result.plot(kind)`` returns a figure that displays.

A notebook shows the last expression of a cell through IPython's display formatter. The
plotting layer never registers its figures with pyplot, so they carry their own PNG view
(``_repr_png_``); these tests check it in a fresh interpreter that never imports pyplot, and
under the inline backend (what ``%matplotlib inline`` and ipykernel use), where the figure
must show once and not again when the cell ends.
"""

import io
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from reactionless import builtin_model
from reactionless.planning import RunContext, run_strategy
from reactionless.plots import compare_results

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: The named plots of the issue, plus the rest of the kinds.
KINDS = ("path", "joints", "torques", "base_angular_velocity", "singularity_index",
         "primitives", "overview")

#: Builds ``result`` (a short run with the series every kind needs), as a notebook would.
SETUP = """
import numpy as np
from reactionless import builtin_model
from reactionless.planning import RunContext, run_strategy

model = builtin_model("paper-planar3")
result = run_strategy(model, model.state([-1.3, 2.9, 2.6]), "joint-trajectory",
                      {"q_final": [-0.9, 2.3, 2.1], "duration": 1.0}, RunContext(output_dt=0.1))
n = len(result.t)
result = result.with_(series={**result.series, "singularity_index": np.linspace(9.0, 6.0, n),
                              "primitive": np.resize([1, -2], n)})
"""


@pytest.fixture(scope="module")
def result():
    namespace: dict = {}
    exec(SETUP, namespace)
    return namespace["result"]


def _png_size(data: bytes) -> tuple[int, int]:
    assert data.startswith(PNG_SIGNATURE)
    return Image.open(io.BytesIO(data)).size


@pytest.mark.parametrize("kind", KINDS)
def test_plot_returns_a_figure_with_a_png_view(result, kind):
    fig = result.plot(kind)
    assert isinstance(fig, Figure)
    width, height = _png_size(fig._repr_png_())
    assert width > 200 and height > 200


def test_aliases_and_default_kind(result):
    assert len(result.plot().axes) == 7  # overview: path, q, qd, tau, omega, S, primitive
    for alias in ("singularity", "omega", "torque", "base-angular-velocity"):
        assert isinstance(result.plot(alias), Figure)


def test_compare_results_has_a_png_view(result):
    fig = compare_results({"a": result, "b": result})
    assert _png_size(fig._repr_png_())[0] > 200


def test_plot_into_given_axes_returns_that_figure(result):
    fig = Figure()
    axes = fig.subplots(1, 2)
    assert result.plot("joints", ax=axes) is fig


def _in_fresh_interpreter(code: str, **env) -> dict:
    script = SETUP + textwrap.dedent(code)
    environment = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    environment.update(env)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300, env=environment, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_displays_in_a_notebook_that_never_imported_pyplot():
    pytest.importorskip("IPython")
    out = _in_fresh_interpreter("""
        import json, sys
        from IPython.core.interactiveshell import InteractiveShell
        shell = InteractiveShell.instance()
        shown = {}
        for kind in KINDS:
            data, _ = shell.display_formatter.format(result.plot(kind))
            shown[kind] = sorted(data)
        print(json.dumps({"shown": shown, "pyplot": "matplotlib.pyplot" in sys.modules}))
    """.replace("KINDS", repr(KINDS)))
    assert out["pyplot"] is False
    for kind in KINDS:
        assert out["shown"][kind] == ["image/png", "text/plain"], kind


def test_displays_once_under_the_inline_backend():
    pytest.importorskip("IPython")
    pytest.importorskip("matplotlib_inline")
    out = _in_fresh_interpreter("""
        import json
        from IPython.core.interactiveshell import InteractiveShell
        shell = InteractiveShell.instance()
        import matplotlib.pyplot as plt  # loads the inline backend, as in a notebook cell
        import matplotlib
        fig = result.plot("path")
        data, _ = shell.display_formatter.format(fig)
        print(json.dumps({"backend": matplotlib.get_backend(), "mimes": sorted(data),
                          "png": data["image/png"][:8].hex() if "image/png" in data else "",
                          "pyplot_figures": plt.get_fignums()}))
    """, MPLBACKEND="module://matplotlib_inline.backend_inline")
    assert "inline" in out["backend"]
    assert out["mimes"] == ["image/png", "text/plain"]
    assert bytes.fromhex(out["png"]) == PNG_SIGNATURE
    assert out["pyplot_figures"] == []  # nothing left for the backend to show a second time


def test_spatial_model_plots(tmp_path):
    model = builtin_model("satellite-7dof")
    state = model.state(np.zeros(model.n))
    res = run_strategy(model, state, "joint-trajectory",
                       {"q_final": np.full(model.n, 0.2).tolist(), "duration": 0.5},
                       RunContext(output_dt=0.1))
    for kind in ("path", "joints", "torques", "base_angular_velocity"):
        assert _png_size(res.plot(kind)._repr_png_())[0] > 200
    assert len(res.plot("path", three_d=True).axes) == 2
