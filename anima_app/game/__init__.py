"""Game logic: player movement, cameras, non-player characters."""
