"""The folders a command writes (an analysis, an allocation, a study, the reproduce report), whole
or not at all.
"""
