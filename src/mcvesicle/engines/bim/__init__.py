"""Boundary-integral engine for vesicles in Stokes flow (spectral, periodic quadrature)."""
