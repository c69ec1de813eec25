"""The record codec: a run as the store keeps it (meta, lean summary, exposure, energy curves) and
back, for schema 3 records and the schema 1 and 2 records a migration or a salvage reads. Pure
bytes and arrays: the SQLite tables are :mod:`simulation.store.results`'.

Lean summary. What a design table reads, so that building one touches no energy curve: the
coverage curve (``coverage_times_s``: the time each 0.1 % level is first reached, inf if never)
and per robot type the largest energy of its robots at every level's time (``level_energy_wh``)
and at the end of the trajectories (``final_energy_wh``, float64, in the JSON header). Times and
level energies are float32 (2^-24 relative: ~0.1 ms at 1000 s, far below the trajectories' own
sampling step), packed as one matrix as :func:`pack_arrays` packs an array: ~7 KB per Case
Study I run, decoded in one inflate. In a column of its own, read only for detection requirements,
the exposure grid and curves (float64).

Energy curves (knots of :class:`~simulation.run.RobotRun`, float32: at most 2^-24 relative
rounding, below 3 % of ``simulation.run.ENERGY_RTOL``). The level energies are computed from
these float32 knots at the stored float32 times, so the lean lookup and interpolating the
decoded curves agree to float32 rounding (~1e-7 relative). A run whose map has targets keeps its
curves at ``ENERGY_RTOL``: a detection requirement finishes between coverage levels and the design
table reads its energies from the curves. A run without targets is only ever read at coverage
levels, whose energies the summary holds exactly, so its curves are re-simplified to
``COVERAGE_ONLY_ENERGY_RTOL`` (1e-3; ~1.1 KB instead of ~5.3 KB per robot), enough for plots and
inspection. Measured on a store of 12,216 runs (the reports'): 48.2 KB per run on disk in schema 2, 18.2
KB in schema 3 (Case Study I 16.3 KB; maps with targets ~26 KB).

Array packing: 4-byte little-endian header length, a JSON header ``[[name, shape, dtype], ...]``,
then zlib of the concatenated arrays. Each array is stored as the differences of consecutive bit
patterns along its last axis (modulo 2^bits: exact) and byte-shuffled by its item size (byte k of
every value together). Positive floats order like their bit patterns, so a smooth increasing
curve becomes small integers, which zlib packs ~1.5x tighter than shuffled floats.
"""
from __future__ import annotations

import functools
import json
import math
import struct
import zlib
from dataclasses import dataclass

import numpy as np

from simulation.evaluator import Evaluation
from simulation.run import RobotRun, RunResult, simplify_energy_curve

SCHEMA_VERSION = "3"  # the store's: schema 3 changed only the records' encoding (the tables are schema 2's)
COVERAGE_ONLY_ENERGY_RTOL = 1e-3  # energy curves of runs without targets (no table reads them)


def _delta_bytes(a: np.ndarray) -> bytes:
    """A contiguous little-endian float array as the modular differences of consecutive bit
    patterns along its last axis (exact, and small for smooth monotone curves), byte-shuffled by
    its item size (module docstring)."""
    width = a.dtype.itemsize
    bits = a.view(f"<u{width}").copy()
    if bits.ndim and bits.shape[-1] > 1:
        bits[..., 1:] -= a.view(bits.dtype)[..., :-1]
    return bits.reshape(-1).view(np.uint8).reshape(-1, width).T.tobytes()


def _from_delta_bytes(raw: bytes, offset: int, shape, dtype: str) -> np.ndarray:
    """Inverse of :func:`_delta_bytes` for the array of ``shape`` and ``dtype`` at ``offset``."""
    width, size = np.dtype(dtype).itemsize, math.prod(shape)
    bits = np.frombuffer(raw, np.uint8, size * width, offset).reshape(width, size).T.copy().view(f"<u{width}")
    bits = bits.reshape(shape)
    if bits.ndim and bits.shape[-1] > 1:
        bits = np.cumsum(bits, axis=-1, dtype=bits.dtype)  # wraps modulo 2^bits, undoing the differences
    return bits.view(dtype)


def pack_arrays(arrays: dict, level: int = 6) -> bytes:
    """Named numeric arrays -> bytes (see the module docstring). Float arrays keep their dtype
    (float32 or float64), anything else becomes float64. O(total size)."""
    header, parts = [], []
    for name, a in arrays.items():
        a = np.asarray(a)
        dtype = "<f4" if a.dtype == np.float32 else "<f8"
        a = np.ascontiguousarray(a, dtype=dtype)
        header.append([name, list(a.shape), dtype])
        parts.append(_delta_bytes(a))
    head = json.dumps(header, separators=(",", ":")).encode()
    return struct.pack("<I", len(head)) + head + zlib.compress(b"".join(parts), level)


def unpack_arrays(blob: bytes) -> dict:
    """Inverse of :func:`pack_arrays` (and of schema 1's all-float64 packing); bit-identical."""
    (n_head,) = struct.unpack_from("<I", blob, 0)
    header = json.loads(blob[4:4 + n_head])
    raw = zlib.decompress(blob[4 + n_head:])
    arrays, offset = {}, 0
    if header and len(header[0]) == 2:  # schema 1: one float64 shuffle over all arrays together
        flat = np.frombuffer(raw, np.uint8).reshape(8, -1).T.copy().view("<f8").reshape(-1)
        for name, shape in header:
            size = math.prod(shape)
            arrays[name] = flat[offset:offset + size].reshape(shape)
            offset += size
        return arrays
    for name, shape, dtype in header:
        arrays[name] = _from_delta_bytes(raw, offset, shape, dtype)
        offset += math.prod(shape) * np.dtype(dtype).itemsize
    if offset != len(raw):
        raise ValueError(f"array payload has {len(raw)} bytes, header describes {offset}")
    return arrays


@dataclass(eq=False)
class RunSummary:
    """The lean view of one stored run: what a design table needs, no energy curve.

    ``evaluation`` is the run's full :class:`~simulation.evaluator.Evaluation` (None for a
    failed run); ``level_energy_wh[t][j]`` is the largest energy any robot of type ``t`` has drawn
    by ``evaluation.coverage_times_s[j]`` (reached levels only), ``final_energy_wh[t]`` the largest
    over whole trajectories.
    """

    key: str
    status: str
    error: str
    evaluation: Evaluation | None
    level_energy_wh: dict
    final_energy_wh: dict

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def energy_by_type_at(self, tau_s: float) -> dict | None:
        """Per robot type, the largest energy drawn up to ``tau_s``, when the summary holds it
        (``tau_s`` infinite, 0 or equal to a reached coverage level's time); None otherwise."""
        if math.isinf(tau_s):
            return dict(self.final_energy_wh)
        if tau_s <= 0.0:  # curves start at zero energy
            return {t: 0.0 for t in self.final_energy_wh}
        times = self.evaluation.coverage_times_s
        j = int(np.searchsorted(times, tau_s, side="left"))
        if j >= len(times) or times[j] != tau_s:
            return None
        return {t: float(levels[j]) for t, levels in self.level_energy_wh.items()}


def _level_energies(robots, times_s: np.ndarray) -> tuple[dict, dict]:
    level, final = {}, {}
    for r in robots:
        clipped = np.clip(times_s, 0.0, r.duration_s)  # unreached levels (inf) take the final energy
        on_curve = np.interp(clipped, r.energy_t_s, r.energy_wh) if len(r.energy_t_s) else np.zeros(len(times_s))
        e = np.where(times_s >= r.duration_s, r.final_energy_wh, on_curve)
        level[r.robot_type] = np.maximum(level[r.robot_type], e) if r.robot_type in level else e
        final[r.robot_type] = max(final.get(r.robot_type, 0.0), r.final_energy_wh)
    return {t: v.astype(np.float32) for t, v in level.items()}, final


def _has_targets(evaluation: Evaluation | None) -> bool:
    return evaluation is not None and np.asarray(evaluation.exposure).size > 0


def _coarsened(robot: RobotRun) -> RobotRun:
    """``robot`` with its float32 curve re-simplified to ``COVERAGE_ONLY_ENERGY_RTOL`` (module docstring)."""
    t_s, e_wh = simplify_energy_curve(robot.energy_t_s.astype(float), robot.energy_wh.astype(float),
                                      rtol=COVERAGE_ONLY_ENERGY_RTOL)
    return RobotRun(robot.robot_type, robot.variant, robot.n_waypoints, robot.duration_s,
                    t_s.astype(np.float32), e_wh.astype(np.float32))


def encode_result(result: RunResult) -> tuple[dict, bytes, bytes, bytes]:
    """(meta, summary blob, exposure blob, energy blob) of a result, as the store keeps it:
    float32 coverage times and energy knots (coverage-only runs: coarse curves), the summary's
    level energies computed from the full-precision float32 knots at the float32 times (module
    docstring)."""
    meta, _ = result.to_record()
    robots = [RobotRun(r.robot_type, r.variant, r.n_waypoints, r.duration_s,
                       np.asarray(r.energy_t_s, np.float32), np.asarray(r.energy_wh, np.float32))
              for r in result.robots]
    body, exposure, info = b"", {}, {}
    ev = result.evaluation
    if ev is not None:
        fractions = np.asarray(ev.coverage_fractions, float)
        times = np.asarray(ev.coverage_times_s, np.float32)
        level, final = _level_energies(robots, times.astype(float))
        info.update(final_coverage=float(ev.final_coverage), types=list(level),
                    final_energy_wh=[final[t] for t in level], n_fractions=len(fractions),
                    regular=bool(np.array_equal(fractions, _regular_fractions(len(fractions)))))
        body = _delta_bytes(np.ascontiguousarray(np.vstack([times, *(level[t] for t in level)]), "<f4"))
        if not info["regular"]:
            body += np.ascontiguousarray(fractions, "<f8").tobytes()
        exposure["exposure_t_s"] = np.asarray(ev.exposure_t_s, float)
        exposure["exposure"] = np.asarray(ev.exposure, float).reshape(-1, len(ev.exposure_t_s))
    if not _has_targets(ev):
        robots = [_coarsened(r) for r in robots]
    energy = {}
    for i, r in enumerate(robots):
        energy[f"energy_t_s.{i}"], energy[f"energy_wh.{i}"] = r.energy_t_s, r.energy_wh
    head = json.dumps(info, separators=(",", ":"), allow_nan=False).encode()
    summary = struct.pack("<I", len(head)) + head + zlib.compress(body, 6)  # zlib checks its own Adler-32
    return meta, summary, pack_arrays(exposure, 9), pack_arrays(energy, 9)


@functools.lru_cache(maxsize=8)
def _regular_fractions(n: int) -> np.ndarray:
    fractions = np.arange(n) / max(n - 1, 1)
    fractions.flags.writeable = False
    return fractions


_NO_EXPOSURE = {"exposure_t_s": np.zeros(0), "exposure": np.zeros((0, 0))}


def _evaluation(info: dict, times: np.ndarray, fractions: np.ndarray | None, exposure_blob: bytes | None):
    exposure = _NO_EXPOSURE if exposure_blob is None else unpack_arrays(exposure_blob)
    return Evaluation(_regular_fractions(info["n_fractions"]) if fractions is None else fractions, times,
                      info["final_coverage"], exposure["exposure_t_s"], exposure["exposure"])


def without_exposure(summary: RunSummary) -> RunSummary:
    """The summary ``decode_summary`` gives without the exposure blob, from one decoded with it
    (the same coverage arrays, shared; no detection data)."""
    ev = summary.evaluation
    if ev is None:
        return summary
    lean = Evaluation(ev.coverage_fractions, ev.coverage_times_s, ev.final_coverage,
                      _NO_EXPOSURE["exposure_t_s"], _NO_EXPOSURE["exposure"])
    return RunSummary(summary.key, summary.status, summary.error, lean, summary.level_energy_wh,
                      summary.final_energy_wh)


def decode_summary(key: str, status: str, error: str, blob: bytes, exposure_blob: bytes | None) -> RunSummary:
    """A :class:`RunSummary`; without ``exposure_blob`` its evaluation has no targets. One inflate
    and a cumulative sum, O(levels x robots), plus the exposure's inflate."""
    (n_info,) = struct.unpack_from("<I", blob, 0)
    info = json.loads(blob[4:4 + n_info])
    evaluation, level, final = None, {}, {}
    if "n_fractions" in info:
        n, types = info["n_fractions"], info["types"]
        raw = zlib.decompress(blob[4 + n_info:])
        expected = 4 * n * (1 + len(types)) + (0 if info["regular"] else 8 * n)
        if len(raw) != expected:
            raise ValueError(f"summary of run {key[:12]} has {len(raw)} bytes, its header describes {expected}")
        matrix = _from_delta_bytes(raw, 0, (1 + len(types), n), "<f4")
        fractions = None if info["regular"] else np.frombuffer(raw, "<f8", n, 4 * n * (1 + len(types)))
        level = dict(zip(types, matrix[1:]))
        final = dict(zip(types, info["final_energy_wh"]))
        evaluation = _evaluation(info, matrix[0].astype(float), fractions, exposure_blob)
    return RunSummary(key, status, error, evaluation, level, final)


def _decode_summary_v2(key: str, status: str, error: str, blob: bytes, exposure_blob: bytes | None) -> RunSummary:
    """A schema 2 summary (CRC-32, header, raw float64 times and float32 level energies), read
    only to migrate or salvage a schema 2 store."""
    crc, n_info = struct.unpack_from("<II", blob, 0)
    if zlib.crc32(memoryview(blob)[4:]) != crc:
        raise ValueError(f"summary of run {key[:12]} fails its CRC-32 check")
    info = json.loads(blob[8:8 + n_info])
    evaluation, level, final = None, {}, {}
    if "n_fractions" in info:
        n, offset = info["n_fractions"], 8 + n_info
        times = np.frombuffer(blob, "<f8", n, offset)
        offset += 8 * n
        fractions = None
        if not info["regular"]:
            fractions = np.frombuffer(blob, "<f8", n, offset)
            offset += 8 * n
        for t, e in zip(info["types"], info["final_energy_wh"]):
            level[t] = np.frombuffer(blob, "<f4", n, offset)
            final[t] = e
            offset += 4 * n
        if offset != len(blob):
            raise ValueError(f"summary of run {key[:12]} has {len(blob)} bytes, its header describes {offset}")
        evaluation = _evaluation(info, times, fractions, exposure_blob)
    return RunSummary(key, status, error, evaluation, level, final)


def decode_result(meta: dict, summary: RunSummary, energy_blob: bytes) -> RunResult:
    arrays = unpack_arrays(energy_blob)
    ev = summary.evaluation
    if ev is not None:
        arrays.update(coverage_fractions=ev.coverage_fractions, coverage_times_s=ev.coverage_times_s,
                      exposure_t_s=ev.exposure_t_s, exposure=ev.exposure)
    return RunResult.from_record(meta, arrays)


def _decoded_record(version: str, key, status, error, meta, summary, exposure, energy) -> RunResult:
    """A schema 2 or 3 record (its runs and curves columns) as the full RunResult."""
    decode = decode_summary if version == SCHEMA_VERSION else _decode_summary_v2
    return decode_result(json.loads(meta), decode(key, status, error, summary, exposure), energy)
