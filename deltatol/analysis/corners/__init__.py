"""The corners of a tolerance box under a linear map (a zonotope): the worst one, the largest, with
proofs.

``support`` the support function, the corner-sign ascent and the direction-set bounds (shared by
the others); ``zonotope`` the candidate corners and the worst corner; ``search`` the corners
within a margin of the largest, with a proof (``gray`` the walk over every corner, ``branch``
the branch and bound over directions, ``kept`` their lists); ``largest`` the largest-corner
estimate with its bound.
"""
