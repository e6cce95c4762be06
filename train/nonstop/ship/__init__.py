"""What models/ ships: ONNX export, how the files are stored, the manifest, and the shared test vectors."""
