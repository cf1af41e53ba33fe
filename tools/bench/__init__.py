"""Speed and output-drift comparison of the LiftFeat implementations on one machine."""
