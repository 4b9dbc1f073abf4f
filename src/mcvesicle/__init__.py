"""mcvesicle: two-dimensional multicomponent vesicles in viscous flow.

Reduced-order theory (Gera, Salac & Spagnolie) and full simulation engines that check it.
"""

__version__ = "0.1.0"
