"""Beat time: units cut on beats, the song grid, the dance planned on it, and the chooser that picks the next unit."""
