"""Training pairs of the lower layer from bilateral-teleoperation logs (SPEC §1, paper §4.3).

Per trial, on the 7 learned DOF (the CRANE-X7 axes except the locked twist joint):

1. state ``s = [θ_f, θ̇_f, τ^res_f]`` (follower) and action ``a = [θ_l, θ̇_l, τ^res_l]`` (leader's
   response) at 2 ms, each channel low-passed forward and backward (zero phase) at 20 rad/s;
2. resampled to 20 ms from 10 shifted starting points (``s[o::10]`` for o = 0..9), ×10 data;
3. at NN step k: input ``x_k = [s_k, θ_f,k+10, θ̇_f,k+10]`` (the follower's own trajectory 10 NN
   steps ahead stands in for the upper layer; or the end of k's chunk, ``upper_target="hold"``), target ``y_k = [s_k+1, a_k+1]``; indices past the
   end repeat the last value (the paper's padding).

Noise and normalization are applied by the trainer (`fgil.train`). Pure numpy; the MCAP
decoding is `fgil.load_trial` (Rust). Errors are `fgil.ParameterError` (a ValueError: data or
settings that cannot make pairs) and `fgil.LogError` (a log or manifest missing or corrupt).
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np

from fgil import _fgil
from fgil._fgil import LogError, ParameterError
from fgil.filters import zero_phase_low_pass
from fgil.layout import DOF_NAMES, INPUT_ORDER, OUTPUT_ORDER
from fgil.trial import load_trial_with_info


@dataclass(frozen=True)
class DatasetConfig:
    """How logs become pairs; defaults are the paper's."""

    #: Zero-phase low-pass cutoff on the 2 ms data [rad/s].
    lowpass_rad_s: float = 20.0
    #: Control ticks per NN step (2 ms → 20 ms).
    stride: int = round(_fgil.NN_PERIOD_SECS / _fgil.CONTROL_PERIOD_SECS)
    #: Shifted starting points of the resampling.
    shifts: int = 10
    #: NN steps ahead of the upper-layer input.
    horizon: int = _fgil.UPPER_CHUNK_STEPS
    #: Control period of the logs [s].
    dt_secs: float = _fgil.CONTROL_PERIOD_SECS
    #: The upper-layer input at step k: "sliding" (the point k+horizon, the paper's equation)
    #: or "hold" (the end of the chunk k falls in, as the runtime feeds it by default).
    upper_target: str = "sliding"
    #: Variance of Gaussian noise added to each raw 2 ms *input* sequence in physical units
    #: (rad, rad/s, N·m) before the low-pass: the paper's sentence read literally
    #: (``--noise raw``). 0: none here (the trainer may add noise in normalized units instead).
    raw_input_noise_variance: float = 0.0
    #: Seed of that noise (one draw per trial, fixed for the run).
    noise_seed: int = 0
    #: Low-pass the network's *inputs* too (the paper: "applied to the training data"). False:
    #: the inputs are the signals as the runtime computes them (encoder angles, pseudo-
    #: derivative, RFOB), only the targets are low-passed (``--input-filter none``).
    filter_inputs: bool = True
    #: The joints the network sees, in order (None: the default arm's, `fgil.layout.DOF_NAMES`);
    #: training sets them from the dataset's arm (its manifest's ``robot``).
    dof_names: tuple[str, ...] | None = None


@dataclass
class Sequences:
    """NN-step sequences of one split: ``x[i]`` (T_i, 35), ``y[i]`` (T_i, 42)."""

    x: list[np.ndarray]
    y: list[np.ndarray]
    files: list[str]

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """All steps stacked, for the memoryless MLP."""
        return np.concatenate(self.x).astype(np.float32), np.concatenate(self.y).astype(np.float32)

    def padded(self) -> tuple[np.ndarray, np.ndarray]:
        """Sequences padded to the longest by repeating their last row (the LSTM's batches)."""
        t_max = max(len(x) for x in self.x)

        def pad(a: np.ndarray) -> np.ndarray:
            return np.concatenate([a, np.repeat(a[-1:], t_max - len(a), axis=0)])

        return (
            np.stack([pad(x) for x in self.x]).astype(np.float32),
            np.stack([pad(y) for y in self.y]).astype(np.float32),
        )


def _axes(joint_names: list[str], path: Path, dof_names: tuple[str, ...] | None) -> list[int]:
    try:
        return [joint_names.index(n) for n in (dof_names or DOF_NAMES)]
    except ValueError as e:
        raise ParameterError(f"{path}: joint names {joint_names} lack a learned DOF ({e})") from None


def trial_state_action(path: Path, cfg: DatasetConfig, trial_index: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Filtered 2 ms state (T, 21), action (T, 21) and the network's input state (T, 21) of one
    bilateral trial: the state itself, or with ``cfg.raw_input_noise_variance`` the state plus
    Gaussian noise drawn before the filter."""
    cols, info = load_trial_with_info(path)
    if "leader_theta_rad" not in cols:
        raise ParameterError(f"{path}: no leader signals (a direct-teaching log cannot train the lower layer)")
    idx = _axes(info.joint_names, path, cfg.dof_names)
    s = np.concatenate([cols[f"follower_{k}"][:, idx] for k in ("theta_rad", "omega_rad_s", "tau_res_nm")], axis=1)
    a = np.concatenate([cols[f"leader_{k}"][:, idx] for k in ("theta_rad", "omega_rad_s", "tau_res_nm")], axis=1)

    def low_pass(v: np.ndarray) -> np.ndarray:
        return zero_phase_low_pass(v, dt_secs=cfg.dt_secs, cutoff_rad_s=cfg.lowpass_rad_s)

    s_in = s
    if cfg.raw_input_noise_variance > 0:
        rng = np.random.default_rng([cfg.noise_seed, trial_index])
        s_in = s + rng.normal(0.0, np.sqrt(cfg.raw_input_noise_variance), s.shape)
    s_filtered = low_pass(s)
    if cfg.filter_inputs:
        s_in = s_filtered if s_in is s else low_pass(s_in)
    return s_filtered, low_pass(a), s_in


def nn_pairs(
    s: np.ndarray, a: np.ndarray, horizon: int, upper_target: str = "sliding", s_in: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Inputs (T, 35) and targets (T, 42) of one 20 ms sequence, padding past the end. The
    inputs come from ``s_in`` (default ``s``), the targets from ``s`` and ``a``."""
    t = len(s)
    k = np.arange(t)
    if upper_target == "sliding":
        ahead = np.minimum(k + horizon, t - 1)
    elif upper_target == "hold":
        ahead = np.minimum((k // horizon + 1) * horizon, t - 1)
    else:
        raise ParameterError(f"upper_target {upper_target!r}: expected 'sliding' or 'hold'")
    s_in = s if s_in is None else s_in
    nxt = np.minimum(k + 1, t - 1)
    dof = s.shape[1] // 3
    x = np.concatenate([s_in, s_in[ahead, : 2 * dof]], axis=1)
    y = np.concatenate([s[nxt], a[nxt]], axis=1)
    return x, y


def build_sequences(paths: list[Path], cfg: DatasetConfig) -> Sequences:
    """Every shifted 20 ms sequence of every trial in ``paths``."""
    xs, ys, files = [], [], []
    for i, p in enumerate(paths):
        s, a, s_in = trial_state_action(p, cfg, i)
        for o in range(min(cfg.shifts, cfg.stride)):
            s_o, a_o, i_o = s[o :: cfg.stride], a[o :: cfg.stride], s_in[o :: cfg.stride]
            if len(s_o) < 2:
                continue
            x, y = nn_pairs(s_o, a_o, cfg.horizon, cfg.upper_target, i_o)
            xs.append(x)
            ys.append(y)
            files.append(p.name)
    if not xs:
        raise ParameterError(f"no usable sequences in {len(paths)} trials")
    return Sequences(xs, ys, files)


def read_manifest(data_dir: Path) -> tuple[list[Path], list[Path], dict]:
    """Train and validation files named by ``data_dir/manifest.json`` (what `collect` writes).

    A manifest missing, unreadable or malformed raises `fgil.LogError`; an incomplete dataset
    (an interrupted collect) `fgil.ParameterError`."""
    path = data_dir / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise LogError(f"{path}: no manifest (make the dataset with `fgil-sim collect --out {data_dir}`)") from None
    except OSError as e:
        raise LogError(f"{path}: cannot read ({e})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise LogError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(manifest, dict):
        raise LogError(f"{path}: lacks the 'train' and 'validation' lists")
    if manifest.get("complete") is False:
        raise ParameterError(f"{path}: the dataset is incomplete (an interrupted collect); run `fgil-sim collect --out {data_dir}` again to finish it")
    lists = [manifest.get(k) for k in ("train", "validation")]
    if not all(isinstance(v, list) for v in lists):
        raise LogError(f"{path}: lacks the 'train' and 'validation' lists")
    train, val = _check_manifest(path, manifest)
    _check_files(path, data_dir, {"train": train, "validation": val})
    return [data_dir / f for f in train], [data_dir / f for f in val], manifest


#: The ``format`` of the manifests `fgil-sim collect` writes (a hand-written one may omit it).
MANIFEST_FORMAT = "fgil-dataset/1"


def _trial_names(path: Path, key: str, names: list) -> list[str]:
    """The trial files of list ``key``, normalized: non-empty relative paths that stay inside
    the dataset folder (training reads what the manifest names, so ``../`` or an absolute
    path would read files of another dataset, or any file), each listed once."""
    out: list[str] = []
    seen: set[str] = set()
    for i, name in enumerate(names):
        parts = PurePosixPath(name).parts if isinstance(name, str) else ()
        if not parts or PurePosixPath(name).is_absolute() or ".." in parts or "\\" in name:
            raise LogError(f"{path}: '{key}'[{i}] = {name!r} is not a file name inside the dataset folder")
        norm = str(PurePosixPath(*parts))
        if norm in seen:
            raise LogError(f"{path}: '{key}' lists {norm!r} twice")
        seen.add(norm)
        out.append(norm)
    if not out:
        raise LogError(f"{path}: '{key}' is empty")
    return out


def _check_manifest(path: Path, manifest: dict) -> tuple[list[str], list[str]]:
    """The train and validation names, or an error naming the key of what training cannot
    trust: a foreign format, a trial name outside the folder, or a validation trial that is
    also trained on (the validation loss, and the checkpoint kept by it, would measure memory
    instead of generalization)."""
    fmt = manifest.get("format", MANIFEST_FORMAT)
    if fmt != MANIFEST_FORMAT:
        raise LogError(f"{path}: 'format' = {fmt!r} is not {MANIFEST_FORMAT!r}")
    if not isinstance(manifest.get("complete", True), bool):
        raise LogError(f"{path}: 'complete' = {manifest['complete']!r} is not true or false")
    train = _trial_names(path, "train", manifest["train"])
    val = _trial_names(path, "validation", manifest["validation"])
    shared = sorted(set(train) & set(val))
    if shared:
        raise LogError(f"{path}: 'validation' shares {len(shared)} of its {len(val)} trials with 'train' (e.g. {shared[0]!r}); a validation trial must not be trained on")
    return train, val


def _check_files(path: Path, data_dir: Path, lists: dict[str, list[str]]) -> None:
    """What the names resolve to: every trial a regular file inside the dataset folder once
    every symlink is followed (a link out of it, or a directory link such as ``up -> ..`` in
    ``up/ds/x.mcap``, reads another folder's files), and no file listed twice under any name:
    two entries that are one file (a symlink, a hard link, ``up//ds/x.mcap`` for ``x.mcap``;
    compared by device and inode) or a byte-for-byte copy would train on a validation trial, or
    weigh one trial twice."""
    root = os.path.realpath(data_dir)
    seen: dict[tuple[int, int], tuple[str, int, str]] = {}
    sizes: dict[int, list[tuple[str, int, str, str]]] = {}
    for key, names in lists.items():
        for i, name in enumerate(names):
            where = f"'{key}'[{i}] = {name!r}"
            real = os.path.realpath(os.path.join(data_dir, name))
            if os.path.commonpath([root, real]) != root:
                raise LogError(f"{path}: {where} resolves to {real}, outside the dataset folder {root}")
            try:
                st = os.stat(real)
            except FileNotFoundError:
                raise LogError(f"{path}: {where}: no such file in the dataset folder") from None
            except OSError as e:
                raise LogError(f"{path}: {where}: cannot be read ({e.strerror})") from None
            if not stat.S_ISREG(st.st_mode):
                raise LogError(f"{path}: {where} is not a regular file")
            first = seen.setdefault((st.st_dev, st.st_ino), (key, i, name))
            if first != (key, i, name):
                raise LogError(f"{path}: {where} is the same file as {_alias(first, key)}")
            sizes.setdefault(st.st_size, []).append((key, i, name, real))
    # Copies: only files of equal size can be equal, so few (if any) are read.
    for group in (g for g in sizes.values() if len(g) > 1):
        digests: dict[str, tuple[str, int, str]] = {}
        for key, i, name, real in group:
            first = digests.setdefault(sha256_of_file(real), (key, i, name))
            if first != (key, i, name):
                raise LogError(f"{path}: '{key}'[{i}] = {name!r} has the same bytes as {_alias(first, key)}")


def _alias(first: tuple[str, int, str], key: str) -> str:
    """The entry ``first`` for a message about an entry of list ``key`` that duplicates it."""
    k, i, name = first
    why = "a validation trial must not be trained on" if k != key else "a trial is listed once"
    return f"'{k}'[{i}] = {name!r} ({why})"


def sha256_of_file(path: str | os.PathLike[str]) -> str:
    """The sha256 of the file at ``path`` (hex), read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


#: Physical floors of a channel's spread, per quantity: the resolution of the CRANE-X7's
#: servo registers (ROBOTIS XM430-W350 control table, shared/crane_x7/NOTES.md §1.4). A channel
#: that varies less than this in the training data carries no information the robot can sense
#: or command; normalizing it by its own tiny spread would turn a closed-loop deviation of a
#: few encoder counts into a 100 σ input (issue 9: the hand).
ENCODER_RESOLUTION_RAD = 2.0 * np.pi / _fgil.ENCODER_PULSES_PER_REV  # present position
VELOCITY_RESOLUTION_RAD_S = _fgil.VELOCITY_LSB_RPM * 2.0 * np.pi / 60.0  # present velocity
# present current, in the torque the runtime logs: the register's unit times the torque constant
# the driver converts with (the default arm's smallest: the XM430-W350's, with the lab's ×1.3)
TORQUE_RESOLUTION_NM = _fgil.CURRENT_LSB_A * min(_fgil.RobotProfile().torque_constants_nm_per_a)

#: The quantity of each block of the input and output vectors.
_QUANTITY = {
    "theta": "theta_rad", "theta_upper": "theta_rad", "theta_cmd": "theta_rad",
    "omega": "omega_rad_s", "omega_upper": "omega_rad_s", "omega_cmd": "omega_rad_s",
    "tau": "tau_nm", "tau_cmd": "tau_nm",
}  # fmt: skip


@dataclass(frozen=True)
class ChannelRule:
    """How channels are scaled for the network (recorded in the weight file as ``channels``).

    ``mode="floor"`` (default): each channel's std is at least the floor of its quantity, and a
    channel whose training std is below that floor is *held*: as an input the network sees it
    as 0 (its training mean), as an output it is left out of the loss and the runtime emits the
    training mean. ``mode="unit"``: the first release's rule (a constant channel gets std 1,
    nothing held), kept for the ablation; it is what the paper's "normalized to mean 0, std 1"
    gives when read literally."""

    mode: str = "floor"
    theta_rad: float = float(ENCODER_RESOLUTION_RAD)
    omega_rad_s: float = float(VELOCITY_RESOLUTION_RAD_S)
    tau_nm: float = float(TORQUE_RESOLUTION_NM)

    def __post_init__(self) -> None:
        if self.mode not in ("floor", "unit"):
            raise ParameterError(f"channel rule {self.mode!r}: expected 'floor' or 'unit'")

    def floors(self, order: tuple[str, ...], dof: int) -> np.ndarray:
        """The floor of every channel of a vector laid out as ``order`` blocks of ``dof``."""
        return np.repeat([getattr(self, _QUANTITY[b]) for b in order], dof)


def normalization(x: np.ndarray, y: np.ndarray, rule: ChannelRule | None = None) -> dict:
    """Per-channel mean and std over the training pairs, and the held channels (``rule``)."""
    rule = rule or ChannelRule()
    dof = x.shape[-1] // len(INPUT_ORDER)

    def stats(a: np.ndarray, order: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, list[int]]:
        flat = a.reshape(-1, a.shape[-1]).astype(np.float64)
        mean, std = flat.mean(axis=0), flat.std(axis=0)
        if rule.mode == "unit":
            return mean.astype(np.float32), np.where(std < 1e-6, 1.0, std).astype(np.float32), []
        floor = rule.floors(order, dof)
        held = [int(i) for i in np.flatnonzero(std < floor)]
        return mean.astype(np.float32), np.maximum(std, floor).astype(np.float32), held

    im, istd, hin = stats(x, INPUT_ORDER)
    om, ostd, hout = stats(y, OUTPUT_ORDER)
    return {
        "input_mean": im, "input_std": istd, "output_mean": om, "output_std": ostd,
        "held_inputs": hin, "held_outputs": hout,
    }  # fmt: skip


def channels_metadata(stats: dict, rule: ChannelRule) -> dict:
    """The ``channels`` entry of the weight file: what was done to which channel, and why."""
    return {
        "rule": rule.mode,
        "std_floor": {"theta_rad": rule.theta_rad, "omega_rad_s": rule.omega_rad_s, "tau_nm": rule.tau_nm},
        "held_inputs": list(stats["held_inputs"]),
        "held_outputs": list(stats["held_outputs"]),
    }
