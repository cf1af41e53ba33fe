"""Synthetic image pairs with exact ground truth: ray-cast 3D scenes and homographic warps of photos."""
