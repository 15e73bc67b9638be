"""The corners of a tolerance box under a linear map (a zonotope): the worst one, the largest, with
proofs.
"""
