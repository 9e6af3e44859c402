"""Results folders: running experiments into them, their summaries, reports and animations."""
