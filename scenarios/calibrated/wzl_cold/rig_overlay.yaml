# Rig overlay written by `ballscrew calibrate` (stage: mechanical).
# Use: ballscrew_rig.load_rig(rig_file, overlay='rig_overlay.yaml').
overlay: {rig: wzl_test_rig, data: wzl_cold_load_test.csv, date: '2026-12-23', calibration: calibration_wzl_cold}
values:
  preload.force_N: {value: 3276.6935442018776, source: 'calibrated: wzl_cold_load_test.csv, 2026-12-23, 1 sigma 216.6 (calibration calibration_wzl_cold, parameter preload.force_N)'}
  load_test.force_offset_N: {value: 245.42183148525032, source: 'calibrated: wzl_cold_load_test.csv, 2026-12-23, 1 sigma 67.03 (calibration calibration_wzl_cold, parameter load_test.force_offset_N)'}
