"""``wheelrail receptance`` (issue 22, point 5): receptance.csv and receptance.png for the
discrete track and both continuous ones; bad input is one line and exit 2."""
from __future__ import annotations

import numpy as np
import pytest

from track_model.discrete.frequency import pinned_pinned_frequency, static_compliance
from track_model.discrete.params import DiscreteTrackParams, RailKind
from track_model.receptance import alpha0
from wheelrail.cli.main import main
from wheelrail.io.scenario_files import builtin

EB = DiscreteTrackParams(rail=RailKind.EULER_BERNOULLI)


def _table(folder) -> np.ndarray:
    assert (folder / "receptance.png").stat().st_size > 0
    text = (folder / "receptance.csv").read_text()
    assert text.splitlines()[0] == "f,s,re,im,abs,phase"
    return np.genfromtxt(text.splitlines(), delimiter=",", names=True)


def _scenario_file(tmp_path, **keys) -> str:
    path = tmp_path / "s.toml"
    path.write_text("".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in keys.items()))
    return str(path)


def test_discrete_track_tends_to_the_static_compliance_and_has_pinned_pinned(tmp_path):
    """Near f = 0 the truncated ring is exact (its residual flexibility); mid-span peaks at the
    closed-form pinned-pinned frequency, where above a sleeper is near its anti-resonance."""
    scenario = _scenario_file(tmp_path, track_model="discrete", rail_beam="euler-bernoulli")
    out = tmp_path / "low"
    assert main(["receptance", scenario, "--s", "0", "0.3", "0.75", "--f-min", "1e-4", "--f-max", "1e-3",
                 "--points", "2", "--out", str(out)]) == 0
    rows = _table(out)
    assert rows.size == 6 and list(rows["s"][:3]) == [0.0, 0.3, 0.75]
    k_inv = static_compliance(EB, [0.0, 0.3, 0.75])
    np.testing.assert_allclose(rows["abs"][:3], k_inv, rtol=1e-6)
    np.testing.assert_allclose(rows["abs"], np.hypot(rows["re"], rows["im"]), rtol=1e-14)
    np.testing.assert_allclose(rows["phase"], np.arctan2(rows["im"], rows["re"]), atol=1e-14)
    out = tmp_path / "pp"
    assert main(["receptance", scenario, "--s", "0", "0.3", "--f-min", "1400", "--f-max", "1440",
                 "--points", "41", "--out", str(out)]) == 0
    rows = _table(out)
    mid, over = rows["abs"][rows["s"] == 0.3], rows["abs"][rows["s"] == 0.0]
    f = rows["f"][rows["s"] == 0.3]
    # the damped peak lies just above the undamped closed form (Timoshenko: 1069.01 against
    # 1068.74 Hz, docs/discrete-track.md); 1 Hz grid
    assert abs(f[np.argmax(mid)] / pinned_pinned_frequency(EB) - 1.0) < 2e-3
    assert mid.max() > 3 * over.max()


def test_continuous_tracks(tmp_path):
    out = tmp_path / "dyn"
    assert main(["receptance", "paper-fig7a-dynamic", "--s", "0", "1.3", "--f-min", "1e-4", "--f-max", "3000",
                 "--points", "50", "--out", str(out)]) == 0
    rows = _table(out)
    p = builtin("paper-fig7a-dynamic").track.params
    assert rows["abs"][0] == pytest.approx(alpha0(p, 0.0), rel=1e-6)  # the load at rest
    np.testing.assert_array_equal(rows["abs"][0::2], rows["abs"][1::2])  # the same at every s
    out = tmp_path / "qs"
    assert main(["receptance", "paper-fig7a", "--s", "0", "--points", "3", "--out", str(out)]) == 0
    rows = _table(out)
    np.testing.assert_array_equal(rows["re"], builtin("paper-fig7a").alpha0)
    np.testing.assert_array_equal(rows["im"], 0.0)


@pytest.mark.parametrize("args, text", [
    (["--s", "0", "--f-min", "-1"], "--f-min must be a finite frequency > 0 Hz"),
    (["--s", "0", "--f-min", "100", "--f-max", "50"], "--f-max must be a finite frequency > --f-min"),
    (["--s", "0", "--points", "1"], "--points must be an integer >= 2"),
    (["--s", "nan"], "--s must be finite positions in m"),
    (["--s", "x"], "invalid float value"),
    ([], "the following arguments are required: --s"),
])
def test_bad_input_is_one_line_and_exit_2(args, text, tmp_path, capsys):
    try:
        code = main(["receptance", "paper-fig7a", *args, "--out", str(tmp_path / "o")])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert text in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
