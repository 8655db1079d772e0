"""The run layer (wheelrail.run): one run_scenario for every backend, fmpy only where FMUs run,
and the Scenario as the one validation boundary (its physics objects built once, then trusted)."""
from __future__ import annotations

import subprocess
import sys
from collections import Counter
from dataclasses import fields

import pytest

import wheelrail
from track_model import receptance
from track_model.irregularity import Corrugation
from track_model.params import TrackParams
from vehicle_model.params import ChainParams, ContactParams
from wheelrail.cosim.coupling.config import CouplingConfig
from wheelrail.model.scenario_keys import KEYS, checked, section_keys
from wheelrail.run import run_scenario

#: Each physics object and the scenario section that builds it from its fields.
PHYSICS = {TrackParams: "track", ChainParams: "vehicle", ContactParams: "contact", CouplingConfig: "coupling",
           Corrugation: "irregularity"}
#: Physics field -> the scenario key the user writes, where they differ (from the one table, KEYS).
RENAMED = {kind: {f.name: key for f in fields(kind) if (key := section_keys(section)[f.name]) != f.name}
           for kind, section in PHYSICS.items()}


def test_the_public_run_scenario_is_the_run_layers():
    import wheelrail.run.scenario

    assert wheelrail.run_scenario is wheelrail.run.scenario.run_scenario is run_scenario


def test_direct_and_batch_runs_never_import_fmpy():
    code = (
        "import sys, wheelrail\n"
        "s = wheelrail.builtin('paper-fig8c').replace(tend=0.002)\n"
        "for backend in ('direct', 'batch'):\n"
        "    assert wheelrail.run_scenario(s, backend=backend).result.P.size == 26\n"
        "assert 'fmpy' not in sys.modules, sorted(m for m in sys.modules if m.startswith('fmpy'))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_every_physics_field_has_the_scenario_key_of_the_one_table():
    for kind, section in PHYSICS.items():
        for f in fields(kind):
            key = section_keys(section)[f.name]  # the section's field of the physics field's name
            assert KEYS[key] == (section, f.name), (kind.__name__, f.name)


def _validations(scenario, backend: str) -> Counter:
    """Constructions of each physics object (and alpha(0; v) evaluations) during one run."""
    codes = {k.__post_init__.__code__: k.__name__ for k in PHYSICS}
    codes[receptance.alpha0.__code__] = "alpha0"
    seen: Counter = Counter()

    def profile(frame, event, arg):  # noqa: ANN001
        if event == "call" and frame.f_code in codes:
            seen[codes[frame.f_code]] += 1

    sys.setprofile(profile)
    try:
        run_scenario(scenario, backend=backend)
    finally:
        sys.setprofile(None)
    return seen


@pytest.mark.parametrize("backend", ["direct", "batch"])
def test_a_run_trusts_the_scenarios_validated_physics(backend):
    s = wheelrail.builtin("paper-fig8c").replace(tend=0.002, irregularity="corrugation")
    # built (and validated) once, by the Scenario; alpha(0; v) once, shared by the track and the scales
    assert _validations(s, backend) == Counter(alpha0=1)
    assert _validations(s, backend) == Counter()  # a second run of the same scenario: nothing again


#: A bad value for each renamed physics field (every row of RENAMED).
BAD = {(ChainParams, "c"): {"c": (-1.0, 1.0)}, (ContactParams, "law"): {"law": "glue"},
       (CouplingConfig, "mode"): {"mode": "both"}}


@pytest.mark.parametrize("kind, field", sorted(BAD, key=str))
def test_a_physics_error_names_the_key_the_user_wrote(kind, field):
    from wheelrail.errors import ScenarioError

    assert {(k, f) for k, row in RENAMED.items() for f in row} == set(BAD)
    key = RENAMED[kind][field]
    with pytest.raises(ScenarioError, match=rf"^scenario key `{key}(\[1\])?` must") as err:
        checked("name", lambda: kind(**BAD[kind, field]), RENAMED[kind])
    assert err.value.key == key
