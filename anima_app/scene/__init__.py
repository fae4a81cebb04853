"""The test-scene file: loading, validation, building render meshes and colliders."""
