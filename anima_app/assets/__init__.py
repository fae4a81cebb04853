"""Assets: glTF 2.0 in and out (``gltf``), the runtime model (``model``), authored characters."""
