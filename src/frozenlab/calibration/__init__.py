"""The calibration against a target's numbers: what the report's comparison counts and what that
count would be by chance (:mod:`.headline`). The older calibration modules (``calibrate``,
``calibration_target``, ``calibration_protocol``, ``calibration_checks``, ``calibration_data``)
move in here with the architecture's next step."""
