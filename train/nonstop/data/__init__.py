"""Data: read the datasets, build the motion cache, cut training windows, audit the split."""
