"""The papers' studies, one module per study; pure computations returning frozen results.

Each study module holds a preset (a robot, its tolerances, its workspace and the paper's
comparison, as a frozen dataclass), a ``run(preset)`` returning a frozen result with numpy
arrays, and the computations it is made of:

- :mod:`.delta_tolerance`: the revolute Delta under link tolerances (paper 000); its worst case
  over the workspace and Table 1 in :mod:`.delta_workspace`, which the compensation shares;
- :mod:`.compensation`: joint commands that take an as-built robot's error back (paper 000's
  Table 1, the Delta's workspace, the arms' survey points);
- :mod:`.serial_links`: the two 6-DOF arms, link by link (paper 001);
- :mod:`.sensitivity`: kinematic sensitivity maps, both Jacobian directions, several planes
  (paper 002); the maps in :mod:`.sensitivity_maps`, the link design and the claims in
  :mod:`.sensitivity_design`;
- :mod:`.calibration`: identify, then compensate (a simulated laser tracker);
- :mod:`.papers`: every value the papers print, with its source.

``deltatol.folders.studies`` writes the results; ``deltatol.folders.reproduce`` reads them into one page.
"""
