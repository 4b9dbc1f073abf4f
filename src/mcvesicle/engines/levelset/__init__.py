"""The Eulerian level-set engine (in progress): flow solver, jet transport, reinitialisation
and contour extraction, each verified on its own; see docs/levelset.md for what is missing."""
