"""Rendered 3D scenes of textured planes and boxes with exact depth and correspondences.

Modules: `textures` (mip-mapped gray textures), `scenes` (rectangles, boxes,
`random_scene`), `camera` (OpenCV pinhole poses, `random_pose_pair`),
`raycast` (`render`), `correspond` (`correspondences`), `surface` (exact
normals), `pair` (`random_pair`, normal labels, cell matches), `sequence`
(the VO fixture), `check` (ORB check of a VO sequence), `bench` (timings).
See README.md in this folder.
"""
