"""The app's screens and overlays: font atlas, 2D drawing, menu, HUD, inspector."""
