"""What a viewer sees of a dance, each measure in its own file: feet (planted feet and their skating), replay (a dance
repeating its own moves)."""
