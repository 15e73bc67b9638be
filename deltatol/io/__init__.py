"""Safe file primitives any layer may use: bounded reads of what a person hands in, output written
whole (:mod:`.output`: marks, files, locks, folders), measurement files.
"""
