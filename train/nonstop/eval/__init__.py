"""Evaluation: the paper's metrics, what a viewer sees, the music-timing measures, scoring and the reports."""
