"""A session's report with pictures: `mgtui report SESSION --html DIR` and the app's export step.

PNG heat maps of the error at every dot per axis and in total (thesis Figs 5.6–5.46): the
gathered error (command needed − desired), and for each test on a moved board the error
before (uncorrected) and after correction on one shared colour scale, so the two compare at a
glance; histograms of the residual; ISO 9283 AP and RP; the thesis-style tables. `index.html`
carries the pictures inside it (data URIs): it opens from disk, nothing is fetched.
"""

from __future__ import annotations

import base64
import io
import re
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the back-end is chosen first)
import numpy as np  # noqa: E402
from matplotlib.colors import Normalize, TwoSlopeNorm  # noqa: E402

from mgtui import commissioning  # noqa: E402
from mgtui.core.stats import rp_mm  # noqa: E402
from mgtui.errors import MgtuiError  # noqa: E402
from mgtui.escaping import html_text, plot_text  # noqa: E402
from mgtui.procedures import verify  # noqa: E402
from mgtui.procedures.moved_board import METHODS as TEST_METHODS  # noqa: E402
from mgtui.report import session_report  # noqa: E402
from mgtui.runtime import Profile  # noqa: E402
from mgtui.storage.atomic import write_folder  # noqa: E402
from mgtui.storage.outputs import check_output, written_by_mgtui  # noqa: E402
from mgtui.storage.records import TRAIN, BoardLanding, Repeat  # noqa: E402
from mgtui.storage.session import Journal, current_points  # noqa: E402

AXES = ("x", "y", "z", "total")


def _grid(dots_errors: list[tuple[tuple[int, int], np.ndarray]], cols: int, rows: int) -> np.ndarray:
    """(rows, cols, 4) errors per dot: x, y, z and total; NaN where a dot has none."""
    g = np.full((rows, cols, 4), np.nan)
    for (c, r), e in dots_errors:
        if 0 <= c < cols and 0 <= r < rows:
            g[r, c, :3] = e
            g[r, c, 3] = float(np.linalg.norm(e))
    return g


def _heat_maps(title: str, states: dict[str, np.ndarray], pitch_mm: float) -> bytes:
    """One row per state (e.g. before / after), one column per axis; x, y, z on one diverging
    scale and the total on one sequential scale, both shared by every row."""
    comps = np.concatenate([s[..., :3].ravel() for s in states.values()])
    totals = np.concatenate([s[..., 3].ravel() for s in states.values()])
    lim = float(np.nanmax(np.abs(comps))) or 1.0
    axis_norm = TwoSlopeNorm(vmin=-lim, vcenter=0.0, vmax=lim)
    total_norm = Normalize(vmin=0.0, vmax=float(np.nanmax(totals)) or 1.0)
    rows, cols = next(iter(states.values())).shape[:2]
    fig, axs = plt.subplots(len(states), 4, figsize=(13, 1.2 + 1.6 * len(states) * max(rows / cols * 2.6, 0.6)),
                            squeeze=False, constrained_layout=True)
    extent = (-pitch_mm / 2, (cols - 0.5) * pitch_mm, -pitch_mm / 2, (rows - 0.5) * pitch_mm)
    for k, (state, g) in enumerate(states.items()):
        for a, axis in enumerate(AXES):
            ax = axs[k, a]
            total = axis == "total"
            im = ax.imshow(g[..., a], origin="lower", extent=extent, cmap="Reds" if total else "RdBu_r",
                           norm=total_norm if total else axis_norm, interpolation="nearest")
            ax.set_title(f"{state}: {axis}", fontsize=9)
            ax.tick_params(labelsize=7)
            ax.set_xlabel("board x (mm)", fontsize=7)
            if a == 0:
                ax.set_ylabel("board y (mm)", fontsize=7)
            if k == len(states) - 1:
                fig.colorbar(im, ax=axs[:, a], shrink=0.8, label="total error (mm)" if total else f"{axis} error (mm)")
    fig.suptitle(title, fontsize=11)
    return _png(fig)


def _histogram(title: str, samples: dict[str, np.ndarray]) -> bytes:
    """Every sample on one axis, and the last (the corrected) again on its own."""
    fig, axs = plt.subplots(1, 2, figsize=(11, 3.2), constrained_layout=True)
    last = list(samples)[-1]
    for ax, shown in ((axs[0], samples), (axs[1], {last: samples[last]})):
        top = max(float(np.max(v)) for v in shown.values()) or 1.0
        bins = np.linspace(0.0, top, 30)
        for name, v in shown.items():
            ax.hist(v, bins=bins, alpha=0.6, label=f"{name} (mean {np.mean(v):.3f} mm, n = {len(v)})")
        ax.set_xlabel("error, total (mm)")
        ax.set_ylabel("dots")
        ax.legend(fontsize=8)
    axs[0].set_title(title, fontsize=10)
    axs[1].set_title(f"{title}: {last} alone", fontsize=10)
    return _png(fig)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def pictures(session: Journal, progress: Callable[[int, int, str], None] | None = None
             ) -> tuple[list[tuple[str, str, bytes]], list[str]]:
    """(file name, caption, PNG) for each picture, and the ISO 9283 lines; `progress(done, total,
    what)` after each picture."""
    g = session.manifest.gather
    if g is None or verify.is_verification(session):
        return [], []                                  # a dial test or a verification: its tables are the record
    pts = [p for p in current_points(session, TRAIN) if p.plane == 0]
    if not pts:
        raise MgtuiError(f"{session.path}: no gathered points yet", "gather the grid first")
    out: list[tuple[str, str, bytes]] = []
    iso: list[str] = []
    tests = sorted({r.phase for r in session.records(BoardLanding)})
    total = 1 + 3 * len(tests)
    tell = progress or (lambda done, total, what: None)
    gathered = _grid([(p.dot, np.subtract(p.commanded_mm, p.desired_mm)) for p in pts], g.cols, g.rows)
    out.append(("gathered.png", "The arm's error at every dot: the command each needed minus where it was",
                _heat_maps("gathered: command needed − desired (plane 0)", {"gathered": gathered}, g.pitch_mm)))
    tell(1, total, "picture 1: the gathered map")
    misses = [float(np.linalg.norm(r.displacement_mm)) for r in session.records(Repeat, phase=TRAIN)]
    if len(misses) > 1:
        iso.append(f"RP = l̄ + 3·S = {rp_mm(misses):.3f} mm over {len(misses)} returns to the gathered points "
                   f"(mean miss {np.mean(misses):.3f} mm)")
    for k, phase in enumerate(tests, start=1):
        name = phase.removeprefix("test:")
        drawn = plot_text(name)
        recs = [r for r in session.records(BoardLanding, phase=phase) if r.displacement_mm is not None]
        by = {m: [(r.dot, np.array(r.displacement_mm)) for r in recs if r.method == m] for m in TEST_METHODS}
        if not all(by.values()):
            continue
        cols = max(d[0] for v in by.values() for d, _ in v) + 1
        rows = max(d[1] for v in by.values() for d, _ in v) + 1
        states = {"before (uncorrected)": _grid(by["uncorrected"], cols, rows),
                  "after (corrected)": _grid(by["corrected"], cols, rows)}
        out.append((f"moved-{k}.png", f"Test {name!r} on the moved board: the error before and after "
                    "correction, on one colour scale", _heat_maps(f"test {drawn}: landing error", states, g.pitch_mm)))
        totals = {m: np.linalg.norm([e for _, e in v], axis=1) for m, v in by.items()}
        out.append((f"moved-{k}-after.png", f"Test {name!r}: the error left after correction, on its own scale",
                    _heat_maps(f"test {drawn}: after correction", {"after (corrected)": states["after (corrected)"]},
                               g.pitch_mm)))
        out.append((f"moved-{k}-histogram.png", f"Test {name!r}: how the errors spread",
                    _histogram(f"test {drawn}", totals)))
        tell(1 + 3 * k, total, f"pictures of test {k} of {len(tests)}")
        for m, t in totals.items():
            iso.append(f"AP, test {name}, {m}: mean {t.mean():.3f} mm, max {t.max():.3f} mm over {len(t)} dots "
                       "(one landing each: AP per dot is its miss)")
    return out, iso


GENERATOR = '<meta name="generator" content="mgtui report">'
"""In every index.html mgtui writes: a folder is replaced only when its index.html has it."""

_LISTED = re.compile(r'<meta name="mgtui-files" content="([^"]*)">')
"""In index.html, the names of the files written with it: only those are ever deleted by --replace."""


def _listed_files(folder: Path) -> set[str]:
    """The files `folder`'s index.html says its report wrote (none if it names none)."""
    try:
        found = _LISTED.search((folder / "index.html").read_text(encoding="utf-8", errors="replace"))
    except OSError:
        return set()
    return {"index.html", *found.group(1).split()} if found else set()


def _replaceable(folder: Path) -> str | None:
    """What keeps `folder` from being replaced whole (None: an mgtui report and only its files)."""
    return written_by_mgtui(_listed_files(folder).__contains__, "the report mgtui wrote there", "index.html",
                            GENERATOR)(folder)


def write_html_report(session: Journal, folder: str | Path, replace: bool = False, profile: Profile | None = None,
                      comparator: Path | None = None, progress: Callable[[int, int, str], None] | None = None) -> Path:
    """The commissioning record: the PNGs and `index.html` as the folder `folder`, written whole (an
    earlier report there only with `replace`); the path of index.html. With `profile`: its identity
    and its verifications; the dial test from `comparator` (default: NAME-comparator beside). File
    names are numbered, never made of test names."""
    folder = check_output(folder, [session.path], replace, folder=True, owned=_replaceable)
    figures, iso = pictures(session, progress)
    title = "commissioning record" if profile is not None else "report"
    parts = [f"<h1>mgtui {title}: session {html_text(session.name)}</h1>",
             f"<p>{html_text(session.manifest.robot.name)}, created {html_text(session.manifest.created)}</p>",
             *commissioning.sections(session, profile, comparator)]
    if iso:
        parts.append("<h2>ISO 9283</h2><ul>" + "".join(f"<li>{html_text(line)}</li>" for line in iso) + "</ul>")
    for name, caption, png in figures:
        data = base64.b64encode(png).decode("ascii")
        parts.append(f"<figure><img alt=\"{html_text(caption)}\" src=\"data:image/png;base64,{data}\">"
                     f"<figcaption>{html_text(caption)} ({html_text(name)})</figcaption></figure>")
    if session.manifest.gather is not None:
        parts.append("<h2>Tables</h2><pre>" + html_text(session_report(session, profile)) + "</pre>")
    listed = f'<meta name="mgtui-files" content="{" ".join(name for name, _, _ in figures)}">'
    page = ("<!doctype html><html><head><meta charset=\"utf-8\">" + GENERATOR + listed + "<title>mgtui report "
            f"{html_text(session.name)}</title><style>body{{font-family:sans-serif;max-width:1200px;margin:auto}}"
            "img{max-width:100%}figure{margin:1.5em 0}pre{background:#f4f4f4;padding:1em;overflow:auto}</style>"
            "</head><body>" + "\n".join(parts) + "</body></html>\n")
    files = {name: png for name, _, png in figures} | {"index.html": page.encode("utf-8")}
    return write_folder(folder, files, replace) / "index.html"
