"""Every figure draws on a quick-run log: a PNG of the expected size that is not blank; a
figure without its data says so instead of crashing."""

import importlib
import shutil
import subprocess
import sys
from pathlib import Path

import duckdb
import numpy as np
import pytest
from PIL import Image

from psl_repro.report import FIGURES

ROOT = Path(__file__).resolve().parents[1]


def check_png(path: Path, min_w=800, min_h=500):
    assert path.is_file() and path.stat().st_size > 10_000
    im = np.asarray(Image.open(path).convert("L"), dtype=float)
    h, w = im.shape
    assert w >= min_w and h >= min_h
    assert im.std() > 15  # not a blank canvas
    assert (im < 200).mean() > 0.01  # a real amount of ink
    return im


@pytest.mark.parametrize("name", FIGURES)
def test_figure_draws_on_quick_log(name, quick_log, tmp_path):
    mod = importlib.import_module(f"paper_figures.{name}")
    path = mod.draw(quick_log, tmp_path)
    assert path.name == mod.FILENAME
    check_png(path)


def test_figure_script_runs_alone(quick_log, tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "paper_figures" / "fig07_goal_rates.py"), "--db", str(quick_log),
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    check_png(tmp_path / "fig07_goal_rates.png")


@pytest.mark.slow
def test_figure_7_of_a_log_without_trials_says_so(quick_log, tmp_path):
    """A log whose trials are gone: Figure 7 draws its note instead of failing on empty columns."""
    copy = tmp_path / "none.duckdb"
    shutil.copy(quick_log, copy)
    con = duckdb.connect(str(copy))
    for t in ("trial_events", "context_signals", "trials"):
        con.execute(f"DELETE FROM {t}")
    con.close()
    from paper_figures import fig07_goal_rates

    png = fig07_goal_rates.draw(copy, tmp_path / "f")
    check_png(png)
    a = np.asarray(Image.open(png).convert("RGB"), dtype=int)
    assert ((abs(a[..., 0] - 0x9b) < 20) & (a[..., 1] < 60) & (a[..., 2] < 60)).sum() > 50  # the note's dark red


def test_figures_without_their_data_say_so(quick_log, tmp_path):
    """No covert runs and no bed-elevator runs: figures still draw, with a note in them."""
    copy = tmp_path / "thin.duckdb"
    shutil.copy(quick_log, copy)
    con = duckdb.connect(str(copy))
    con.execute("DELETE FROM trials WHERE mode = 'covert' OR condition IN ('bed-elevator', 'storage-tv')")
    con.close()
    from paper_figures import fig05_laser_scans, fig10_storage_room, fig11_bed_elevator

    con = duckdb.connect(str(copy), read_only=True)
    try:
        for mod in (fig05_laser_scans, fig10_storage_room, fig11_bed_elevator):
            full = np.asarray(Image.open(mod.draw(quick_log, tmp_path / "full")).convert("RGB"), dtype=int)
            thin = np.asarray(Image.open(mod.draw(con, tmp_path / "thin")).convert("RGB"), dtype=int)
            check_png(tmp_path / "thin" / mod.FILENAME)
            # the note is drawn in its dark red (#9b1c1c), which the full figure does not use as much
            red = lambda a: ((abs(a[..., 0] - 0x9b) < 20) & (a[..., 1] < 60) & (a[..., 2] < 60)).sum()  # noqa: E731
            assert red(thin) > red(full) + 50, mod.__name__
    finally:
        con.close()
