"""Training of the default LiftFeat weights: distillation from XFeat, losses, calibration, shipping."""
