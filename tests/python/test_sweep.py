"""pdlab.sweep: a study's variants in this process, with pdlab run STUDY.toml's up-to-date rule
(same resolved configuration, same code, completed: skipped) and its index files."""
import json

import pandas as pd
import pytest

import pdlab
from conftest import COARSE, RS, same, without_timing

GRID = {"material.gradient": ["linear", "exponential", "trigonometric"]}


@pytest.fixture(scope="module")
def base():
    return pdlab.Experiment(RS, set=COARSE)


def test_three_point_sweep_then_up_to_date(base, tmp_path):
    out = tmp_path / "sw"
    t = pdlab.sweep(base, GRID, jobs=2, out=out)
    assert isinstance(t, pd.DataFrame) and len(t) == 3
    assert list(t["material.gradient"]) == GRID["material.gradient"]
    assert list(t["variant"]) == ["gradient_linear", "gradient_exponential", "gradient_trigonometric"]
    assert (t["status"] == "completed").all() and not t["skipped"].any()
    assert (t["steps"] == 1000).all()
    idx = json.loads((out / "sweep.json").read_text())
    assert [v["variant"] for v in idx["variants"]] == list(t["variant"])
    assert (out / "sweep.csv").read_text().count("\n") == 4
    # Each variant is the run the Experiment gives on its own, bit for bit.
    alone = base.with_set({"material.gradient": "exponential"}).run(threads=1)
    disk = pdlab.load(t["out"][1])
    assert without_timing(disk.summary) == without_timing(alone.summary)
    assert same(disk.field("damage"), alone.field("damage"))
    again = pdlab.sweep(base, GRID, jobs=2, out=out)
    assert again["skipped"].all() and (again["status"] == "completed").all()
    forced = pdlab.sweep(base, {"material.gradient": ["linear"]}, out=out, force=True)
    assert not forced["skipped"].any()


def test_changed_override_reruns_only_that_variant(base, tmp_path):
    out = tmp_path / "sw"
    pdlab.sweep(base, {"time.end": [10e-6, 20e-6]}, out=out, set={"output.snapshots": [0.0]})
    t = pdlab.sweep(base, {"time.end": [10e-6, 20e-6]}, out=out, set={"output.snapshots": [0.0, 10e-6]})
    assert not t["skipped"].any()  # the resolved configuration changed for both
    t = pdlab.sweep(base, [{"time.end": 10e-6}, {"time.end": 30e-6}], out=out, set={"output.snapshots": [0.0, 10e-6]})
    assert list(t["skipped"]) == [True, False]
    assert list(t["variant"]) == ["end_1e-05", "end_3e-05"]


def test_grid_product_and_names(base, tmp_path):
    t = pdlab.sweep(base, {"time.end": [5e-6, 10e-6], "model.bond": ["average", "harmonic"]}, out=tmp_path / "p",
                    set={"output.snapshots": [0.0]}, jobs=2)
    assert list(t["variant"]) == ["end_5e-06__bond_average", "end_5e-06__bond_harmonic",
                                  "end_1e-05__bond_average", "end_1e-05__bond_harmonic"]
    assert list(t["steps"]) == [125, 125, 250, 250]


def test_bad_variant_raises_before_anything_runs(base, tmp_path):
    with pytest.raises(pdlab.InputError, match="variant gradient_nonsense") as e:
        pdlab.sweep(base, {"material.gradient": ["linear", "nonsense"]}, out=tmp_path / "bad")
    assert e.value.exit_code == 2 and "unknown gradient plugin" in str(e.value)
    assert not (tmp_path / "bad").exists()


def test_python_plugin_change_reruns(base, tmp_path):
    out = tmp_path / "pl"

    @pdlab.gradient_law("sweep_law")
    def law(a, b, t):
        return a + (b - a) * t
    grid = {"material.gradient": ["sweep_law"]}
    assert not pdlab.sweep(base, grid, out=out)["skipped"][0]
    assert pdlab.sweep(base, grid, out=out)["skipped"][0]

    @pdlab.gradient_law("sweep_law")
    def law2(a, b, t):  # another function under the same name: other code, other results
        return a + (b - a) * t * t
    t = pdlab.sweep(base, grid, out=out)
    assert not t["skipped"][0] and t["status"][0] == "completed"


def test_ctrl_c_stops_the_sweep(base, tmp_path):
    """SIGINT while the first variant sets up: it stops at its first step, the others never
    start, and the sweep raises pdlab.InterruptedError with the table so far."""
    import os
    import signal
    sent = []

    @pdlab.gradient_law("sweep_interrupting")
    def law(a, b, t):
        if not sent:
            sent.append(1)
            os.kill(os.getpid(), signal.SIGINT)
        return a + (b - a) * t
    with pytest.raises(pdlab.InterruptedError) as e:
        pdlab.sweep(base, {"material.gradient": ["sweep_interrupting", "linear", "exponential"]}, out=tmp_path / "i")
    t = e.value.result
    assert e.value.exit_code == 130 and len(t) == 3
    assert not (t["status"] == "completed").any()
    assert (tmp_path / "i" / "gradient_linear.log").read_text().startswith("pdlab: interrupted: not started")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
