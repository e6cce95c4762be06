"""The networks (Predictor, RefineBank, TransitBank in networks.py) and the rollout that dances with them."""
