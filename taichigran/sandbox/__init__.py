"""Applications built on the engine and the renderers: the interactive sandbox
(:mod:`~taichigran.app.sandbox`)."""
