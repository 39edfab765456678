"""The validation loop: synthesise data with a hidden effect, diagnose which effect a model is
missing, calibrate it."""
