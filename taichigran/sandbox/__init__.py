"""The interactive sandbox: a preset run live in a window, acted on, scripted from a console, and
handed to a run. :mod:`~taichigran.sandbox.lab` (the experiment, no window),
:mod:`~taichigran.sandbox.window` (GGUI), :mod:`~taichigran.sandbox.plots`,
:mod:`~taichigran.sandbox.console`, :mod:`~taichigran.sandbox.edits`, :mod:`~taichigran.sandbox.tap`,
:mod:`~taichigran.sandbox.view`, :mod:`~taichigran.sandbox.hook_panel`."""
