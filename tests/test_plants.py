"""Two user plants that are not the two-torque body, each from one file: verify, generate, harness, simulate."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from codegen.context import rule_c
from codegen.lowering import lower
from design.loader import load_design
from harness.run import run_harness
from harness.vectors import unphysical_params
from rbsteer.cli import main
from rbsteer.simulate import make_setup, read_csv, simulate, write_csv

HERE = Path(__file__).parent / "plants"
THREE = str(HERE / "rigid_body_three_torques.py")
DUFFING = str(HERE / "duffing.py")
#: file -> (design name, nx, nu, every claim's verdict)
PLANTS = {
    THREE: ("detumble-3", 3, 3, {"vdot": "holds", "v-positive": "holds", "convergence": "holds", "larc": "holds",
                                 "saturation-region": "holds", "sampled": "holds"}),
    DUFFING: ("duffing-backstepping", 2, 1,
              {"vdot": "holds", "v-positive": "holds", "convergence": "holds", "larc": "holds",
               "saturation-region": "holds", "sampled": "holds"}),
}


@pytest.mark.parametrize("path", list(PLANTS))
def test_verify_decides_every_claim(path, capsys):
    name, _, _, verdicts = PLANTS[path]
    assert main(["verify", "--design", path, "--json"]) == 0
    got = {r["id"]: r["verdict"] for r in json.loads(capsys.readouterr().out)}
    assert got == verdicts


def test_kinetic_energy_vdot_holds_for_every_body_through_the_coupling_definitions():
    d = load_design(THREE)
    (free,) = [c for c in main_claims(d) if c.id == "vdot"]
    assert free.verdict == "holds" and "with the definitions J23 = (j2 - j3)/j1" in free.evidence
    numeric = d.with_plant(d.plant.with_values((900.0, 800.0, 600.0)))
    (num,) = [c for c in main_claims(numeric) if c.id == "vdot"]
    assert num.verdict == "holds" and "definitions" not in num.evidence


def test_the_coupling_fallback_still_refutes_a_wrong_claim():
    import dataclasses

    d = load_design(THREE)
    wrong = dataclasses.replace(d, vdot="-2*K*(w1**2 + w2**2 + w3**2)", name="detumble-wrong")
    (c,) = [c for c in main_claims(wrong) if c.id == "vdot"]
    assert c.verdict == "fails"


def main_claims(d):
    from design.ledger import design_claims

    return design_claims(d)


@pytest.mark.parametrize("path", list(PLANTS))
def test_generate_derives_sizes_names_units_and_rules_from_the_plant(path, tmp_path, capsys):
    name, nx, nu, _ = PLANTS[path]
    assert main(["generate", "--design", path, "--out", str(tmp_path)]) == 0
    assert "every claim decided" in capsys.readouterr().out
    d = load_design(path)
    prefix = lower(d).prefix
    header = (tmp_path / f"{prefix}.h").read_text()
    up = prefix.upper()
    assert f"#define {up}_NX {nx} " in header and f"#define {up}_NU {nu} " in header
    assert f"`rbsteer verify --design {path}`" in header  # the design as the user named it
    for s in d.plant.states:
        assert f"{s.name} [{s.unit}]" in header
    source = (tmp_path / f"{prefix}.c").read_text()
    index = {n: i for i, n in enumerate(d.vector_names)}
    for rule in d.rules:  # every validity rule, rendered from its data
        assert f"if (!({rule_c(rule, index)}))" in source  # exact where Python is (codegen.context)
    assert "rad/s" not in header or d.plant.name.startswith("rigid-body")


def test_duffing_rules_reach_the_vectors():
    d = load_design(DUFFING)
    bad = unphysical_params(d)
    assert [0.0, 8.0, 4.0, 1.0, 2.0] in bad  # m > 0
    assert [2.0, -9.0, 4.0, 1.0, 2.0] in bad  # k_lin >= 0: zero is allowed, a negative value is not
    assert not d.vector_valid([2.0, -9.0, 4.0, 1.0, 2.0]) and d.vector_valid([2.0, 0.0, 0.0, 1.0, 2.0])


@pytest.mark.c
@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("path", list(PLANTS))
def test_harness_passes_every_mode(path, real):
    res = run_harness(load_design(path), real, n_random=300, steps=5000)
    assert res.ok, "\n".join(m.output for m in res.modes)
    vec, loop, api = res.modes
    assert vec.passed >= 3 * 300 and loop.passed == 5000 // 100 + 1 and api.passed > 0
    if real == "double":
        assert re.search(r"worst relative error 0 ", loop.output), loop.output


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
@pytest.mark.parametrize("path", list(PLANTS))
def test_simulate_steers_to_rest(path, mode, tmp_path):
    d = load_design(path)
    tr = simulate(make_setup(d, mode=mode, dt=1e-2))
    assert tr.x.shape[1] == d.plant.nx and tr.tau.shape[1] == d.plant.nu
    assert np.linalg.norm(tr.x[-1]) < 1e-3 * max(1.0, np.linalg.norm(tr.x[0])) + 1e-4
    assert np.all(np.diff(tr.V) <= 1e-12 * np.maximum(1.0, tr.V[:-1]))
    csv = tmp_path / "run.csv"
    write_csv(tr, csv)
    headers, data = read_csv(csv)
    want = [f"{s.name} [{s.unit}]" for s in d.plant.states] + [f"{i.name} [{i.unit}]" for i in d.plant.inputs]
    assert set(want) <= set(headers) and data.shape[1] == len(headers)


def test_simulate_command_on_a_user_plant(capsys):
    assert main(["simulate", "--design", DUFFING, "--x0", "-0.5,0.2", "--t-final", "10"]) == 0
    out = capsys.readouterr().out
    assert "x1 = " in out and " m, x2 = " in out and "m/s" in out
    assert main(["simulate", "--design", DUFFING, "--inertia", "0,8,4"]) == 2
    assert "m = 0.0 kg must be > 0" in capsys.readouterr().err
