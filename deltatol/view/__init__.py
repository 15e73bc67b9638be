"""What people look at: figures, meshcat scenes, HTML reports. Nothing below this layer imports
matplotlib or meshcat.
"""
