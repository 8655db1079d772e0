"""Measured rail profiles (CSV) and the model's file reading: one-line errors naming the
file, the line and the key."""
from __future__ import annotations

from pathlib import Path

import pytest

from track_model.irregularity import ProfileIrregularity
from wheelrail.errors import ScenarioError
from wheelrail.files import read_text
from wheelrail.io.scenario_files import read_profile_csv


# ------------------------------------------------------------------ CSV profiles
def write(tmp_path: Path, text: str, name: str = "profile.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("header", ["", "x,z\n", "x [m]; z [m]\n"])
def test_profile_csv_read_and_linear_interpolation(tmp_path: Path, header: str) -> None:
    """Linear interpolation between the rows, the rows themselves exactly, zero outside."""
    rows = [(10.0, 0.0), (10.5, -2e-4), (11.0, 1e-4), (12.0, 0.0)]
    text = header + "# a comment\n" + "\n".join(f"{x}, {z}" for x, z in rows) + "\n\n"
    prof = read_profile_csv(write(tmp_path, text))
    assert isinstance(prof, ProfileIrregularity)
    for x, z in rows:
        assert prof(x) == z
    assert prof(10.25) == pytest.approx(-1e-4, rel=1e-12)
    assert prof(10.75) == pytest.approx(-0.5e-4, rel=1e-12)
    assert prof(11.5) == pytest.approx(0.5e-4, rel=1e-12)
    assert prof(11.1) == pytest.approx(1e-4 * 0.9, rel=1e-12)
    assert prof(9.999) == 0.0 and prof(12.001) == 0.0 and prof(-5.0) == 0.0 and prof(1e6) == 0.0


def test_profile_csv_accepts_semicolons_and_scientific_notation(tmp_path: Path) -> None:
    prof = read_profile_csv(write(tmp_path, "0;0\n1.0e0;-3.5E-4\n2;0\n"))
    assert prof(0.5) == pytest.approx(-1.75e-4, rel=1e-12)


def test_profile_csv_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"`profile_file` .*nope.csv.* does not exist"):
        read_profile_csv(tmp_path / "nope.csv")


@pytest.mark.parametrize(
    "text, lineno",
    [
        ("x,z\n0,0\n1,abc\n2,0\n", 3),
        ("0,0\n1,2,3\n", 2),
        ("0,0\n1\n", 2),
        ("0,0\nx,z\n1,0\n", 2),  # a header only as the first line
    ],
)
def test_profile_csv_malformed_line_is_named(tmp_path: Path, text: str, lineno: int) -> None:
    with pytest.raises(ValueError, match=rf"`profile_file` profile.csv line {lineno}: expected two numbers"):
        read_profile_csv(write(tmp_path, text))


@pytest.mark.parametrize("text", ["0,0\n1,1\n1,2\n", "0,0\n2,1\n1,2\n"])
def test_profile_csv_non_increasing_x(tmp_path: Path, text: str) -> None:
    with pytest.raises(ValueError, match=r"`profile_file` profile.csv: `x` must be strictly increasing"):
        read_profile_csv(write(tmp_path, text))


@pytest.mark.parametrize("text", ["0,0\n1,nan\n2,0\n", "0,0\nnan,1\n2,0\n", "0,0\n1,inf\n"])
def test_profile_csv_non_finite_values(tmp_path: Path, text: str) -> None:
    with pytest.raises(ValueError, match=r"`profile_file` profile.csv: `x` and `z` must be finite"):
        read_profile_csv(write(tmp_path, text))


@pytest.mark.parametrize("text", ["", "x,z\n", "0,0\n"])
def test_profile_csv_needs_two_rows(tmp_path: Path, text: str) -> None:
    with pytest.raises(ValueError, match=r"`profile_file` profile.csv: `x` and `z` must hold the same number "
                                         r"\(>= 2\) of samples"):
        read_profile_csv(write(tmp_path, text))


def test_profile_csv_with_a_byte_order_mark_keeps_its_first_row(tmp_path: Path) -> None:
    """A UTF-8 BOM (as spreadsheet programs write) is not part of the first row."""
    path = tmp_path / "bom.csv"
    path.write_bytes("\ufeff0,0\n1,-1e-4\n2,0\n".encode("utf-8"))
    prof = read_profile_csv(path)
    assert prof.x == (0.0, 1.0, 2.0)


@pytest.mark.parametrize("content", [b"\x89PNG\r\n\x1a\n\x00\x00", b"0,0\n\xff\xfe1,1\n", b"0,0\x00\n1,1\n"])
def test_binary_files_are_named_not_decoded(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "image.csv"
    path.write_bytes(content)
    with pytest.raises(ScenarioError, match=r"image.csv is not (UTF-8 text|a text file)"):
        read_profile_csv(path)


def test_a_folder_is_not_a_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"is a folder, not a file"):
        read_text(tmp_path, "scenario file")
