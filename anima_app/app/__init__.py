"""The game application: menu, controls screen, the game session, HUD, inspector (GameApp)."""
