"""Training: the three stages (train.py), data parallelism (dist.py), and the checkpoint every command reads."""
