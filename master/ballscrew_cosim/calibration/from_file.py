"""``ballscrew calibrate FILE``: a file with ``stage: mechanical`` is a mechanical calibration
(:mod:`.mechanical`), every other file a thermal particle-swarm stage (:mod:`.thermal`)."""
from __future__ import annotations

from pathlib import Path

from ballscrew_rig import UserInputError
from ballscrew_rig.safe_yaml import load_yaml_mapping

from ..output_folder import MECHANICAL_CALIBRATION, OutputFolder
from ..files import reported_if_full
from .mechanical.calibrate import calibrate_mechanical
from .mechanical.config import load_mechanical_calibration
from .thermal.calibrate import calibrate
from .thermal.config import load_calibration


def calibrate_from_file(path: Path, scheduler: str | None = None, out_dir: Path | None = None,
                        resume: bool = True) -> dict:
    """``ballscrew calibrate FILE``: validate the calibration file and run it. A file with
    ``stage: mechanical`` is a mechanical calibration (:mod:`.mechanical.calibrate`: rig values from a cold
    load test; ``scheduler`` and ``resume`` do not apply); every other file is a thermal PSO stage.

    Parameters
    ----------
    path
        Calibration YAML (see ``scenarios/calibration_bearings.yaml``).
    scheduler
        Address of a running Dask scheduler; default: the file's, else a LocalCluster.
    out_dir
        Output folder; default: the file's ``output_dir``, else ``results/<name>``.
    resume
        Continue from ``checkpoint.json`` in the output folder if it exists.

    Returns
    -------
    dict
        ``best_parameters``, ``best_cost``, ``start_cost``, ``cost_history``, ``index_table`` (CSV
        path), ``plots``, ``wall_s``, ``workers``, ... (also in ``result.json``).

    Raises
    ------
    UserInputError
        Any mistake in the file, the logs or the scheduler address.
    """
    raw = load_yaml_mapping(Path(path), "calibration")
    if "stage" in raw and raw["stage"] != "mechanical":  # a wrong value, not an unknown key
        raise UserInputError(f"calibration '{path}': key 'stage' has value {raw['stage']!r}; allowed: 'mechanical' "
                             "(rig values from a cold load test), or no 'stage' key (a thermal PSO stage)")
    if raw.get("stage") == "mechanical":
        return _calibrate_mechanical_staged(Path(path), out_dir)
    cal = load_calibration(path)
    with reported_if_full(out_dir or cal.output_path(), "the checkpoint of the last whole iteration is kept "
                                                         "(the calibration resumes from it)"):
        return calibrate(cal, scheduler=scheduler, out_dir=out_dir, resume=resume)


def _calibrate_mechanical_staged(path: Path, out_dir: Path | None) -> dict:
    """A mechanical calibration written like a run's folder (:class:`~ballscrew_cosim.output_folder.OutputFolder`):
    locked, checked and staged before the fit, moved into place whole at the end."""
    cal = load_mechanical_calibration(path)
    with OutputFolder(out_dir or cal.output_path(), MECHANICAL_CALIBRATION) as folder:
        result = folder.relocate(calibrate_mechanical(cal, out_dir=folder.staging))  # result.json: names only
        folder.commit()
    return result
