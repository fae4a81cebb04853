"""The authored characters: a 49-bone western cowboy and three townsfolk, modelled,
rigged, skinned and keyframed in code (see docs/characters.md)."""
