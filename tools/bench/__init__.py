"""Speed comparison of LiftFeat implementations on one machine (issue #8)."""
