"""The plots of a run (thesis Figs. 32, 48-52) and the optional GIF of the temperature field (§6.2)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from ballscrew_rig.units import KELVIN_OFFSET_K  # noqa: E402
from ballscrew_rig.vocabulary import SENSOR_GROUPS  # noqa: E402

from .coupling.master import CouplingResult  # noqa: E402
from .coupling.protocol import MechanicalResult  # noqa: E402
from .scenario import Scenario  # noqa: E402


def write_plots(scenario: Scenario, result: CouplingResult, coupling_nodes: dict[str, np.ndarray],
                plot_dir: Path, bands: dict | None = None) -> list[Path]:
    """Write every plot of the run into ``plot_dir``; returns the files written. ``bands``
    (:func:`ballscrew_cosim.calibration.mechanical.prediction_band.prediction_bands`) shade the displacement plot."""
    plot_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    if scenario.outputs.plots:
        constant = scenario.thermal.constant_temperatures_degC is not None
        if not constant:
            written.append(_sensors(result, plot_dir / "sensors.png"))
        written.append(_axis_temperatures(scenario, result, coupling_nodes, plot_dir / "temperature_along_axis.png"))
        written.append(_displacement(result, plot_dir / "displacement_vs_load.png", bands,
                                    scenario.rig_data.displacement_sensor.mount))
        written.append(_pressure({"cold": result.friction_cold, "warm": result.friction_warm},
                                 "Contact pressure per ball, cold and warm (cf. thesis Fig. 50)",
                                 plot_dir / "contact_pressure_cold_warm.png"))
        written.append(_pressure({f"{name} ({z * 1000:.0f} mm)": r for name, (z, r) in result.travel_positions.items()},
                                 "Contact pressure per ball, nut at start / middle / end of travel (cf. Fig. 52)",
                                 plot_dir / "contact_pressure_travel.png"))
        if not constant:
            written.append(_friction(result, plot_dir / "friction_torque.png"))
    if scenario.outputs.gif.enabled and result.recorder.frames:
        written.append(write_gif(scenario, result, coupling_nodes, plot_dir / "temperature_field.gif"))
    return written


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _sensors(result: CouplingResult, path: Path) -> Path:
    df = result.recorder.timeseries_frame()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True, sharey=True)
    hours = df["time_s"] / 3600.0
    for ax, (title, names) in zip(axes.ravel(), SENSOR_GROUPS):
        for name in names:
            ax.plot(hours, df[f"{name}_degC"], label=name, lw=1.2)
        ax.set_title(title, fontsize=10)
        ax.legend(ncol=2, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [h]")
    for ax in axes[:, 0]:
        ax.set_ylabel("temperature [degC]")
    fig.suptitle("Virtual sensors T1-T18 (cf. thesis Fig. 32)")
    return _save(fig, path)


def component_axis_positions(scenario: Scenario, coupling_nodes: dict[str, np.ndarray],
                             nut_position_m: float) -> dict[str, np.ndarray]:
    """Axial coordinate of every coupling node in the spindle frame [m]."""
    nuts = scenario.rig_data.nuts
    offsets = {"spindle": None, "nut": nuts.test_nut.center_offset_m, "counternut": nuts.counter_nut.center_offset_m}
    out = {}
    for key, table in coupling_nodes.items():
        z = np.asarray(table, dtype=float).reshape(-1, 2)[:, 0]
        out[key] = z if offsets.get(key) is None else z + nut_position_m + offsets[key]
    return out


def _axis_profiles(z: np.ndarray, temps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean temperature of the nodes at each axial position, sorted by z."""
    zr = np.round(z, 9)
    keys, inverse = np.unique(zr, return_inverse=True)
    mean = np.bincount(inverse, weights=temps) / np.bincount(inverse)
    return keys, mean


def _axis_temperatures(scenario: Scenario, result: CouplingResult, coupling_nodes: dict[str, np.ndarray],
                       path: Path) -> Path:
    zs = component_axis_positions(scenario, coupling_nodes, result.final_nut_position_m)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for key, label in (("spindle", "spindle"), ("nut", "test nut"), ("counternut", "counter nut")):
        temps = np.asarray(result.final_coupling_temperatures[key], dtype=float)
        if temps.size == 0:
            continue
        z, t = _axis_profiles(zs[key], temps)
        ax.plot(z * 1000.0, t - KELVIN_OFFSET_K, label=label, lw=1.5)
    ax.set_xlabel("z along the spindle [mm]")
    ax.set_ylabel("temperature [degC]")
    ax.set_title(f"Temperature along the axis at t = {scenario.duration_s / 3600:.2f} h (cf. thesis Fig. 49)")
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _displacement(result: CouplingResult, path: Path, bands: dict | None = None,
                  sensor_mount: str = "thread_at_test_nut") -> Path:
    loads = np.array([lc.axial_load_N for lc in result.load_cases], dtype=float)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    lines = {}
    lines["cold"], = ax.plot(loads, [lc.cold.displacement_m * 1e6 for lc in result.load_cases], "o-",
                             label="cold (before the run)")
    lines["warm"], = ax.plot(loads, [lc.warm.displacement_m * 1e6 for lc in result.load_cases], "s-",
                             label="warm (end of run)")
    if sensor_mount != "thread_at_test_nut":  # else the sensor reads the displacement itself
        for which, marker in (("cold", "o--"), ("warm", "s--")):
            ax.plot(loads, [getattr(lc, which).sensor_displacement_m * 1e6 for lc in result.load_cases], marker,
                    color=lines[which].get_color(), mfc="none", label=f"{which}, the sensor on the {sensor_mount}")
    if bands is not None and bands["uncertainty"].get("band_meaningful", True):
        k = bands["uncertainty"]["sigma"]
        order = np.argsort(loads)
        for which in ("cold", "warm"):
            b = np.array([c[f"displacement_{which}_um_band"] for c in bands["load_cases"]], dtype=float)
            ax.fill_between(loads[order], b[order, 0], b[order, 1], color=lines[which].get_color(), alpha=0.25,
                            lw=0, label=f"{which} +/- {k:g} sigma")
    ax.set_xlabel("axial load on the test nut (load sensor) [N]")
    ax.set_ylabel("displacement of the test nut [um]")
    cold_z, warm_z = result.load_case_nut_positions_m
    ax.set_title(f"Test nut relative to the thread next to it (cf. thesis Fig. 48)\nnut at {cold_z * 1000:.0f} mm "
                 f"cold, {warm_z * 1000:.0f} mm warm", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def ball_pressure(res: MechanicalResult) -> tuple[np.ndarray, np.ndarray, str]:
    """Axial position [mm] (or index) and the larger contact pressure of each ball [MPa]."""
    p = np.asarray(res.balls.get("max_pressure_Pa", []), dtype=float)
    if p.ndim == 2:
        p = p.max(axis=0) if p.shape[0] == 2 and p.shape[1] != 2 else p.max(axis=1)
    x = np.asarray(res.balls.get("axial_position_m", []), dtype=float)
    if x.ndim == 2:
        x = x[0] if x.shape[0] == 2 and x.shape[1] != 2 else x[:, 0]
    if x.size == p.size and x.size:
        return x * 1000.0, p / 1e6, "ball axial position [mm]"
    return np.arange(p.size, dtype=float), p / 1e6, "ball index"


def _pressure(results: dict[str, MechanicalResult], title: str, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    xlabel = "ball"
    for label, res in results.items():
        x, p, xlabel = ball_pressure(res)
        if x.size > 1 and xlabel.startswith("ball axial"):  # no line across the gap between the nuts
            gaps = np.flatnonzero(np.diff(x) > 5.0 * np.median(np.diff(x)))
            x, p = np.insert(x, gaps + 1, np.nan), np.insert(p, gaps + 1, np.nan)
        ax.plot(x, p, ".-", label=label, lw=1.0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("max. contact pressure [MPa]")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _friction(result: CouplingResult, path: Path) -> Path:
    df = result.recorder.timeseries_frame()
    ex = result.recorder.exchanges_frame()
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(df["time_s"] / 3600.0, df["nut_friction_torque_Nm"], lw=0.8, label="torque fed to the thermal model")
    ax.plot(ex["time_s"] / 3600.0, ex["mechanical_friction_torque_Nm"], "o", ms=3,
            label="mechanical model at the exchanges")
    ax.set_xlabel("time [h]")
    ax.set_ylabel("nut friction torque [N m]")
    ax.set_title(f"Nut friction torque ({result.exchange_steps} exchange steps)")
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, path)


def write_gif(scenario: Scenario, result: CouplingResult, coupling_nodes: dict[str, np.ndarray], path: Path) -> Path:
    """Animated temperature of spindle and nuts along the axis, one frame per ``frame_interval_s``.

    Streamed: the frames are read one at a time from the recorder's spool file and each rendered
    image goes to the file at once (:class:`GifStream`), so memory holds one frame, not the run."""
    frames = result.recorder.frames
    rng = scenario.outputs.gif.temperature_range_degC
    if rng is None:
        lo, hi = np.inf, -np.inf
        for _, _, temps in frames:
            values = np.concatenate([np.ravel(v) for v in temps.values()])
            lo, hi = min(lo, float(np.min(values))), max(hi, float(np.max(values)))
        rng = (lo - KELVIN_OFFSET_K, hi - KELVIN_OFFSET_K + 1e-6)
    with GifStream(path, frame_duration_ms=200) as gif:
        for t, nut_position, temps in frames:
            zs = component_axis_positions(scenario, coupling_nodes, nut_position)
            fig, ax = plt.subplots(figsize=(8, 3))
            for key, r0 in (("spindle", 0.0), ("nut", 1.0), ("counternut", 1.0)):
                table = np.asarray(coupling_nodes[key], dtype=float).reshape(-1, 2)
                if table.size == 0:
                    continue
                r = table[:, 1] * 1000.0 + (40.0 if r0 else 0.0)
                sc = ax.scatter(zs[key] * 1000.0, r, c=np.asarray(temps[key]) - KELVIN_OFFSET_K, cmap="inferno",
                                vmin=rng[0], vmax=rng[1], s=6)
            fig.colorbar(sc, ax=ax, label="degC")
            ax.set_xlabel("z [mm]")
            ax.set_ylabel("r [mm] (nuts lifted by 40 mm)")
            ax.set_title(f"t = {t / 60:.0f} min")
            fig.tight_layout()
            fig.canvas.draw()
            gif.append(np.asarray(fig.canvas.buffer_rgba())[..., :3])
            plt.close(fig)
    return path


class GifStream:
    """An animated GIF (GIF89a) written one frame at a time.

    Pillow encodes each frame as a one-frame GIF with its own adaptive palette; its image block
    (descriptor, palette as the local colour table, LZW data) is appended to the file behind our own
    graphic control extension (the frame delay). Pillow's and imageio's multi-frame writers keep
    every frame until the end.
    """

    def __init__(self, path: Path, frame_duration_ms: int) -> None:
        self._fh = open(path, "wb")
        self._delay_cs = max(1, round(frame_duration_ms / 10))
        self._size: tuple[int, int] | None = None
        self.frames = 0

    def __enter__(self) -> "GifStream":
        return self

    def append(self, rgb: np.ndarray) -> None:
        """Append one RGB frame (height x width x 3, uint8); every frame must have the first one's size."""
        import io
        import struct

        from PIL import Image

        image = Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8), "RGB")
        if self._size is None:
            self._size = image.size
            self._fh.write(b"GIF89a" + struct.pack("<HHBBB", *image.size, 0, 0, 0))  # no global colour table
            self._fh.write(b"\x21\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00")  # loop for ever
        elif image.size != self._size:
            raise ValueError(f"GIF frame {self.frames} is {image.size}, the first was {self._size}")
        buf = io.BytesIO()
        image.quantize(256).save(buf, format="GIF")
        self._fh.write(b"\x21\xf9\x04\x00" + struct.pack("<H", self._delay_cs) + b"\x00\x00")
        self._fh.write(_gif_image_block(buf.getvalue()))
        self.frames += 1

    def __exit__(self, exc_type, exc, tb) -> None:  # noqa: ANN001
        if self._size is not None:
            self._fh.write(b"\x3b")
        self._fh.close()


def _gif_image_block(data: bytes) -> bytes:
    """The first image of a GIF file as a block with a local colour table (the global one moved there)."""
    packed = data[10]
    table = 3 * 2 ** ((packed & 7) + 1) if packed & 0x80 else 0
    global_table, at = data[13:13 + table], 13 + table
    while data[at] == 0x21:  # extensions of the one-frame file: skipped (we write our own)
        at += 2
        while data[at]:
            at += data[at] + 1
        at += 1
    if data[at] != 0x2C:
        raise ValueError("Pillow wrote a GIF without an image descriptor")
    descriptor, at = bytearray(data[at:at + 10]), at + 10
    if descriptor[9] & 0x80:
        local = 3 * 2 ** ((descriptor[9] & 7) + 1)
        colour_table, at = data[at:at + local], at + local
    elif global_table:
        colour_table = global_table
        descriptor[9] = (descriptor[9] & 0x40) | 0x80 | (packed & 7)
    else:
        raise ValueError("Pillow wrote a GIF frame without a colour table")
    end = at + 1  # LZW minimum code size, then sub-blocks up to the empty one
    while data[end]:
        end += data[end] + 1
    return bytes(descriptor) + colour_table + data[at:end + 1]
