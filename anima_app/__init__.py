"""7S-Anima: a real-time character-animation test scene.

The package is split by domain (see docs/ARCHITECTURE.md): ``mathx`` (batched quaternion
and transform maths), ``assets`` (glTF in and out, the authored characters), ``anim``
(skeleton, clips, animator, IK), ``physics`` (rapier3d world and character controller),
``scene`` (the test-scene file), ``game`` (player, cameras, NPCs), ``render`` (moderngl),
``bench`` (``anima bench``) and ``commands`` (the other ``anima`` sub-commands).
"""

__version__ = "0.1.0"
