"""A mismatched FMU never runs silently (issue 11, point 2, and the wrong GUID of point 5).

What the other tests already cover: FMUs of another chain length or vehicle refused by
`wheelrail run` and `export-ssp --fmu-dir` (tests/test_vehicle_file_interop.py), of another
contact count or wheel positions (tests/test_fmu_multi_contact.py), a wrong GUID at
fmi2Instantiate (tests/test_native_fmi.py, and for every kind of FMU tests/test_fmi_call_fuzz.py).
Here the two remaining ways in:

* an FMU without a wheelrail build record (built by another version, or edited) in
  ``--fmu-dir``: refused with exit 2, naming the file and what to do;
* ``wheelrail sweep --fmu-dir`` with FMUs built for another vehicle: refused with exit 2
  before any case runs, naming both, and no sweep folder left behind (it left one with an
  empty results store: fixed in wheelrail/sweep/run.py).
"""
from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path


from wheelrail.cli import main


def _strip_build_record(fmu: Path) -> None:
    """``fmu`` without its VendorAnnotations Tool "wheelrail" (the build record), in place."""
    tmp = fmu.with_name(f".{fmu.name}.stripped")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text, n = re.subn(r'<Tool name="wheelrail">.*?</Tool>', "", data.decode(), flags=re.S)
                assert n == 1, "no build record to strip"
                data = text.replace("<VendorAnnotations></VendorAnnotations>", "").encode()
            dst.writestr(item, data)
    tmp.replace(fmu)


def test_fmus_without_a_build_record_are_refused(fmu_dir: Path, tmp_path: Path, capsys) -> None:
    folder = tmp_path / "fmus"
    folder.mkdir()
    for name in ("Track.fmu", "Vehicle.fmu"):
        _strip_build_record(Path(shutil.copy2(fmu_dir / name, folder / name)))
    code = main(["run", "paper-fig8c", "--tend", "0.01", "--fmu-dir", str(folder), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "has no wheelrail build record" in err and "rebuild it with `wheelrail build`" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out" / "summary.json").exists()


def test_sweep_refuses_fmus_of_another_vehicle_before_running(fmu_build, tmp_path: Path, capsys) -> None:
    four = fmu_build(4).folder
    sweep = tmp_path / "study.toml"
    sweep.write_text('scenario = "paper-fig8c"\ntend = 0.01\nbackend = "fmu"\n[grid]\nv = [60.0, 100.0]\n')
    out = tmp_path / "sweep"
    code = main(["sweep", str(sweep), "--fmu-dir", str(four), "--out", str(out), "--workers", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "built for a chain of 4 masses, the scenario needs a chain of 3 masses" in err, err
    assert "Traceback" not in err
    assert not out.exists()  # nothing of value was written: no half-made sweep folder
