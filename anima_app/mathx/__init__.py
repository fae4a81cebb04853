"""Batched quaternion and transform maths (``quat``, ``transform``)."""

from . import quat, transform

__all__ = ["quat", "transform"]
