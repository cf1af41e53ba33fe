"""Evaluation of checkpoints and of the peers (ORB, SIFT, XFeat) on held-out, rendered and public pairs."""
