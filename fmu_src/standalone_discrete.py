"""The discretely supported track (track_model = "discrete", issue 22) in the standalone FMUs.

The C (``standalone/wr_discrete.c``) steps the very arrays the Python model steps: those of the
scenario's :class:`track_model.discrete.moving.DiscreteMovingResponse` (built as the direct
backend builds it, :func:`wheelrail.model.assemble.discrete_response`, on the ring modes of
:func:`wheelrail.model.fit_cache.cached_ring_modes`).  They are too big for C literals (the
Timoshenko UIC60 ring keeps K = 9098 modes: 56 MB), so they travel as the binary file
``resources/ring.bin`` (:func:`ring_file`, layout in wr_discrete.c), which the FMU reads at
instantiation; the build's sizes and the file's checksum are compiled in (:func:`discrete_data`),
so a missing, truncated, corrupt or foreign file is refused with a logged message.

The ring's keys (the rail, pads, sleepers, ballast, the track file) are fixed at build time
(:func:`is_build_key`); ``bay_x0``, wheel 1's start past a sleeper, stays settable.  FMI 2.0
and 3.0 alike: the FMU finds the file through the resource location its host passes at
instantiation (FMI 2.0 a file: URI, FMI 3.0 a folder's path).
"""
from __future__ import annotations

import struct

import numpy as np

from wheelrail.model.choices import TrackModel
from wheelrail.model.scenario import Scenario
from wheelrail.model.scenario_sections import DISCRETE_KEYS

#: The file in the FMU's resources, and its header (wr_discrete.c: RING_MAGIC, RING_VERSION).
RING_FILE, RING_MAGIC, RING_VERSION = "ring.bin", b"WRRING01", 1
#: Track.fmu parameters a rebuild must change for the discrete track (the ring depends on them).
DISCRETE_BUILD = ("track_file", *DISCRETE_KEYS.values())


def is_discrete(scenario: Scenario) -> bool:
    return scenario.track.track_model == TrackModel.DISCRETE


def is_build_key(scenario: Scenario, name: str) -> bool:
    """Whether Track.fmu parameter ``name`` is fixed at build time by the discrete track."""
    return is_discrete(scenario) and name in DISCRETE_BUILD


def rail_words(scenario: Scenario) -> tuple[str, str] | None:
    """How Track.fmu's description names the discrete track: (the rail, its model); None for a
    continuous one."""
    if not is_discrete(scenario):
        return None
    return ("a rail on pads, sleepers and ballast every sleeper_spacing",
            f"discrete (the ring's modes, read from resources/{RING_FILE}; wheel 1 at bay_x0 past a sleeper at t = 0)")


def _response(scenario: Scenario):  # noqa: ANN202
    from wheelrail.model.assemble import discrete_response

    return discrete_response(scenario)


def ring_file(scenario: Scenario) -> bytes:
    """resources/ring.bin of the scenario's discrete track: the header and the response's own
    arrays (its Hermite coefficients, per-element inputs and scaled outputs, Bloch roots)."""
    r = _response(scenario)
    m = r.modes
    K, n_el, n_bays = m.lam.size, m.cell.n_el, m.n_bays
    head = RING_MAGIC + struct.pack("<4q4d", RING_VERSION, K, n_el, n_bays, m.params.d, m.cell.h, m.params.EI,
                                    r._shear)
    arrays = (m.lam.astype("<c16"), m.bloch.astype("<f8"), r._hinv, m.residual,
              r._inp.view(np.complex128), r._out.view(np.complex128), r._roots)
    return head + b"".join(np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<")).tobytes() for a in arrays)


def checksum(data: bytes) -> tuple[int, int]:
    """s1 = sum of the little-endian 64-bit words, s2 = sum of the running s1 (mod 2^64)."""
    words = np.frombuffer(data, dtype="<u8")
    with np.errstate(over="ignore"):
        running = np.cumsum(words, dtype=np.uint64)
        return int(running[-1]), int(running.sum(dtype=np.uint64))


def discrete_data(scenario: Scenario) -> str:
    """The C (wr_data.c) of the build's ring: its sizes and the checksum of its file (0 modes
    for a continuous track)."""
    K = n_el = n_bays = s1 = s2 = 0
    if is_discrete(scenario):
        ring = ring_file(scenario)
        K, n_el, n_bays = struct.unpack_from("<3q", ring, len(RING_MAGIC) + 8)
        s1, s2 = checksum(ring)
    return (f"const int wr_discrete_n_modes = {K}, wr_discrete_n_el = {n_el}, wr_discrete_n_bays = {n_bays};\n"
            f"const unsigned long long wr_discrete_sum1 = {s1}ULL, wr_discrete_sum2 = {s2}ULL;\n")


def resources(scenario: Scenario) -> dict[str, bytes]:
    """The FMU's resource files of the scenario's track, by name (none for a continuous track)."""
    return {RING_FILE: ring_file(scenario)} if is_discrete(scenario) else {}
