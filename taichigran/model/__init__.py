"""The model in plain Python and numpy (no Taichi): the formulas of docs/model.md that the engine,
the runs, the I/O, the analysis and the command line share.

- :mod:`~taichigran.model.shaking`: the container motion w(t), w'(t) and Gamma;
- :mod:`~taichigran.model.stability`: the stable time step of the contact springs;
- :mod:`~taichigran.model.sizing`: the sizes of the engine's arrays (partner slots, bytes);
- :mod:`~taichigran.model.insertion`: particle sizes and random non-overlapping insertion;
- :mod:`~taichigran.model.box`: the container's corners, one convention for runs, files and analysis;
- :mod:`~taichigran.model.msd`: the (r)MSD core shared by the on-the-fly accumulator and the analysis.
"""
