"""Shared set-up of the pdlab Python tests: a coarse rousseau_single (dx = 2 mm: 76 x 18 points,
a second or so per run), the pdlab executable of the same build (PDLAB_EXE, set by ctest) for
comparisons with the command line."""
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import pdlab

ROOT = Path(__file__).resolve().parents[2]
RS = str(ROOT / "experiments" / "rousseau_single.toml")
# Coarse and short: 2 mm grid (horizon 8 mm), 40 us (the wave reaches the crack, which starts
# to grow), snapshots at 0, 20 and 40 us.
COARSE = {"discretization.dx": 2e-3, "time.end": 40e-6, "output.snapshots": [0.0, 20e-6, 40e-6]}
# The whole 150 us on the 2 mm grid: the crack grows (about 0.3 s a run).
COARSE_FULL = {"discretization.dx": 2e-3}


def coarse_overrides_cli():
    return [f"{k}={pdlab.literal(v)}" for k, v in COARSE.items()]


@pytest.fixture(scope="session")
def pdlab_exe():
    exe = os.environ.get("PDLAB_EXE") or str(ROOT / "build" / "pdlab")
    if not os.path.exists(exe):
        pytest.skip("the pdlab executable of this build is needed (PDLAB_EXE)")
    return exe


def cli(exe, *args, cwd=None):
    return subprocess.run([exe, *args], capture_output=True, text=True, cwd=cwd)


def same(a, b):
    """Equal bit for bit, NaN equal to NaN."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


def without_timing(summary):
    """A summary without what depends on the clock (wall times, rates) or on where it ran."""
    drop = {"wall_time_s", "setup_time_s", "model_time_s", "bond_updates_per_s", "threads", "source_file"}
    return {k: v for k, v in summary.items() if k not in drop}


def nan_equal_json(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b
