"""Nonstop: data, training and ONNX export for "You Never Stop Dancing" (Sun et al. 2022)."""
