"""Measurements of peer engines on the current machine (not part of the app or its tests).

Each module here needs the peer engine installed in a throwaway environment; none of
them is a dependency of 7S-Anima, and the test suite never imports them.
"""
