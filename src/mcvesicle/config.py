"""Validated run configuration: one schema for every engine, read from TOML.

Every model rejects unknown keys and non-finite numbers and is checked where it is built,
so an engine never sees an invalid configuration. A ``[paper]`` table (the paper's own
parameters eps, Q, C, lambda, kappa_bar, M) is expanded into the canonical physical form by
:mod:`mcvesicle.parameters`; :func:`Config.to_toml` writes that canonical form.

Example::

    engine = "theory"
    [physics]
    reduced_area = 0.99865
    viscosity_ratio = 1.0
    capillary = 0.01
    [membrane]
    bending = [{mode = 2, amplitude = 0.008, phase = 0.0}]
    [numerics]
    t_end = 12.566
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import tomli_w
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    ValidatorFunctionWrapHandler,
    field_validator,
    model_validator,
)

from . import parameters as par
from .errors import ConfigError

_STRICT = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


def _number(value: Any) -> Any:
    """Refuse what lax coercion would turn into a number: strings ("0.1") and booleans."""
    if isinstance(value, str | bool):
        raise ValueError(f"expected a number, not a {type(value).__name__}")
    return value


Float = Annotated[float, BeforeValidator(_number)]
Int = Annotated[int, BeforeValidator(_number)]


class FourierMode(BaseModel):
    """One term ``amplitude * cos(mode * theta0 + phase)`` of a field of the material label."""

    model_config = _STRICT
    mode: Int = Field(ge=1, le=512)
    amplitude: Float
    phase: Float = 0.0


def _evaluate(modes: tuple[FourierMode, ...], theta0: np.ndarray) -> np.ndarray:
    out = np.zeros_like(theta0)
    for m in modes:
        out += m.amplitude * np.cos(m.mode * theta0 + m.phase)
    return out


class SpontaneousCurvature(BaseModel):
    """a*H~(theta0) = mean + sum of modes (eq. (2.14) ``eq: achi``)."""

    model_config = _STRICT
    mean: Float = 0.0
    modes: tuple[FourierMode, ...] = ()

    def evaluate(self, theta0: np.ndarray) -> np.ndarray:
        return self.mean + _evaluate(self.modes, np.asarray(theta0, dtype=float))


class Membrane(BaseModel):
    """Material fields over the Lagrangian label theta0 (the polar angle at t = 0).

    ``bending``: B/<B> = 1 + sum amplitude*cos(mode*theta0 + phase); it must stay positive.
    """

    model_config = _STRICT
    bending: tuple[FourierMode, ...] = ()
    spontaneous_curvature: SpontaneousCurvature = SpontaneousCurvature()

    @model_validator(mode="after")
    def _positive_bending(self) -> Membrane:
        theta0 = np.linspace(0.0, 2.0 * np.pi, 4096, endpoint=False)
        low = float(np.min(self.bending_stiffness(theta0)))
        if low <= 0.0:
            raise ValueError(
                f"bending: B/<B> = 1 + sum of modes must stay positive, its minimum is {low:.4g}"
            )
        return self

    def bending_stiffness(self, theta0: np.ndarray) -> np.ndarray:
        return 1.0 + _evaluate(self.bending, np.asarray(theta0, dtype=float))

    @property
    def max_mode(self) -> int:
        modes = [m.mode for m in self.bending] + [m.mode for m in self.spontaneous_curvature.modes]
        return max(modes, default=0)


class Physics(BaseModel):
    """Dimensionless physical parameters: lengths by a = L/(2 pi), time in strain units."""

    model_config = _STRICT
    reduced_area: Float = Field(gt=0.0, le=1.0)
    viscosity_ratio: Float = Field(default=1.0, gt=0.0)
    capillary: Float = Field(gt=0.0)
    flow: Literal["shear", "extensional", "poiseuille", "none"] = "shear"
    channel_width: Float = Field(default=5.0, gt=0.0)  # Poiseuille half-width, in units of a


#: Below this reduced area the default initial shape is the ellipse: the mode-2 shape
#: r = 1 + s cos 2 theta is convex only for s <= 1/5, i.e. reduced_area >= 0.9444, and
#: becomes a dumbbell with a sharp waist below (curvature -26 at 0.65).
MODES_MIN_REDUCED_AREA = 0.95


def default_kind(reduced_area: float) -> str:
    """The initial shape used when ``initial.kind`` is not given."""
    return "modes" if reduced_area >= MODES_MIN_REDUCED_AREA else "ellipse"


class Initial(BaseModel):
    """Initial shape, with its reduced area fixed exactly by ``physics.reduced_area``.

    ``kind = "modes"``: r(theta)/a = 1 + s*(cos(2(theta - inclination)) + sum w_n
    cos(n theta + phase_n)) with relative weights w_n (``shape``) and amplitude s found by
    root finding. ``kind = "ellipse"``: an ellipse with its long axis at ``inclination``
    (smoother than "modes" at small reduced area; the theory takes its radius modes).
    Without ``kind`` the configuration chooses "modes" for reduced_area >= 0.95 and
    "ellipse" below (:func:`default_kind`); ``config expand`` shows the
    choice. A "modes" shape that cannot reach ``physics.reduced_area`` is refused.
    ``center`` places the centroid (it matters in Poiseuille flow, between walls and
    among other vesicles); ``size`` is the vesicle's L/(2 pi) in units of the length unit
    a (boundary-integral engine; 1 for one vesicle, whose own a is the unit).
    """

    model_config = _STRICT
    kind: Literal["modes", "ellipse"] = "modes"
    inclination: Float = math.pi / 4
    shape: tuple[FourierMode, ...] = ()
    center: tuple[Float, Float] = (0.0, 0.0)
    size: Float = Field(default=1.0, gt=0.0, le=100.0)

    def modes_direction(self) -> dict[int, tuple[float, float]]:
        """{n: (p_n, q_n)} of the "modes" shape: mode 2 at ``inclination`` plus ``shape``."""
        direction: dict[int, tuple[float, float]] = {
            2: (np.cos(2 * self.inclination), np.sin(2 * self.inclination))}
        for m in self.shape:
            p, q = direction.get(m.mode, (0.0, 0.0))
            direction[m.mode] = (p + m.amplitude * np.cos(m.phase),
                                 q - m.amplitude * np.sin(m.phase))
        return direction


class Numerics(BaseModel):
    """Discretisation. ``dt`` is the step (bim) or output spacing (theory), in strain units."""

    model_config = _STRICT
    t_end: Float = Field(default=10.0, gt=0.0)
    dt: Float = Field(default=0.01, gt=0.0)
    points: Int = Field(default=64, ge=8, le=8192)
    # bim: the run doubles N (up to this) when the membrane outgrows its resolution;
    # None: max(512, points)
    max_points: Int | None = Field(default=None, ge=8, le=8192)
    modes: Int | None = Field(default=None, ge=2, le=256)
    closure: Literal["area", "paper"] = "area"
    advection: Literal["mean", "full"] = "mean"
    order: Literal[1, 2] = 2
    rtol: Float = Field(default=1e-10, gt=0.0, lt=1e-2)
    spacing: Literal["arclength", "parameter"] = "parameter"
    startup: Int = Field(default=8, ge=0, le=16)  # bim: the first step is dt 2^-startup
    adaptive: bool = True  # bim: error-controlled steps up to dt
    tolerance: Float = Field(default=1e-7, gt=0.0, le=1e-2)  # bim: area/length drift per strain
    filter: bool = False
    area_tol: Float = Field(default=1e-2, gt=0.0)
    length_tol: Float = Field(default=1e-2, gt=0.0)
    checkpoint_every: Int = Field(default=500, ge=1)
    reparametrize_every: Int = Field(default=0, ge=0)  # steps; 0: never
    # bim: "ale" points keep their arclength places (the material slides past them),
    # "material" points move with the membrane
    tangential_velocity: Literal["ale", "material"] = "ale"
    linear_solver: Literal["gmres", "direct"] = "gmres"  # bim: how each step's system is solved
    linear_tol: Float = Field(default=1e-12, ge=1e-15, le=1e-6)  # gmres relative residual

    @property
    def points_limit(self) -> int:
        """The most points a bim run may refine to (``max_points``, default max(512, N))."""
        return max(512, self.points) if self.max_points is None else self.max_points

    @model_validator(mode="after")
    def _steps(self) -> Numerics:
        if self.dt > self.t_end:
            raise ValueError(f"dt ({self.dt}) must not exceed t_end ({self.t_end})")
        if self.points % 2:
            raise ValueError(f"points must be even, got {self.points}")
        if self.max_points is not None and self.max_points < self.points:
            raise ValueError(f"max_points ({self.max_points}) must be at least points "
                             f"({self.points})")
        if self.tangential_velocity == "ale" and self.reparametrize_every:
            raise ValueError("reparametrize_every: ALE points (tangential_velocity = 'ale') "
                             "stay equispaced in arclength and need none; set it to 0 or use "
                             "tangential_velocity = 'material'")
        return self


class LevelSet(BaseModel):
    """The Eulerian engine's box and grid (``engine = "levelset"``), lengths in units of a.

    The box is periodic in x, [0, width), with walls at y = +-height/2 that move at
    +-height/2 (simple shear) or rest (``physics.flow = "none"``); ``cells`` square cells
    across the width. The vesicle's centroid starts at (width/2, 0) + ``initial.center``.
    """

    model_config = _STRICT
    cells: Int = Field(default=64, ge=16, le=1024)
    box: tuple[Float, Float] = (8.0, 8.0)
    reynolds: Float = Field(default=1e-3, ge=0.0, le=100.0)
    reinit_every: Int = Field(default=10, ge=1)
    filter_cells: Float = Field(default=4.0, ge=0.0, le=16.0)  # shortest interface wavelength
    fields_every: Int = Field(default=0, ge=0)  # steps between saved grid fields; 0: none
    linear_tol: Float = Field(default=1e-9, ge=1e-13, le=1e-4)  # GMRES relative residual
    # SBDF order of the step, the membrane's and the flow's (docs/levelset.md, "Time scheme")
    order: Literal[1, 2] = 2

    @field_validator("box")
    @classmethod
    def _box_size(cls, box: tuple[float, float]) -> tuple[float, float]:
        if min(box) < 3.0:
            raise ValueError(f"width and height must be at least 3 (a vesicle has radius "
                             f"about 1), got {list(box)}")
        return box

    @model_validator(mode="after")
    def _cells(self) -> LevelSet:
        width, height = self.box
        cells_y = height * self.cells / width
        if abs(cells_y - round(cells_y)) > 1e-9 or round(cells_y) < 16:
            raise ValueError(f"box height / width * cells must be a whole number of cells "
                             f"(at least 16), got {cells_y:.6g}")
        return self

    @property
    def cells_y(self) -> int:
        return round(self.box[1] * self.cells / self.box[0])

    @property
    def spacing(self) -> float:
        return self.box[0] / self.cells

    @property
    def membrane_points(self) -> int:
        """Points on the membrane: one per two cells along its length 2 pi, even, >= 16.

        The continuum surface force spreads over four cells, so the grid cannot resolve
        point forces that vary faster (kept coarser, the coupled system stays well posed).
        """
        return max(16, 2 * round(math.pi / (2.0 * self.spacing)))


class Output(BaseModel):
    model_config = _STRICT
    save_every: Int = Field(default=1, ge=1)


class Contact(BaseModel):
    """The short-range repulsion that keeps membranes off each other and off walls
    (boundary-integral suspensions): a force per length f = strength (range / d - 1) e on a
    membrane point at distance d < range from another membrane or a wall, e pointing away
    from it (``engines/bim/interactions.contact_force``)."""

    model_config = _STRICT
    range: Float = Field(default=0.1, gt=0.0, le=1.0)  # in units of a
    strength: Float = Field(default=10.0, ge=0.0)  # in units of mu shear_rate a


class Probes(BaseModel):
    """Fixed points where the flow is recorded at every saved frame (``[probes]``): the
    fluid's velocity and pressure there, in ``probe_velocity_x``, ``probe_velocity_y`` and
    ``probe_pressure`` (time, probe); NaN at t = 0 and while a membrane covers a point or
    passes too near it. The boundary-integral engine evaluates its layer potentials
    (:mod:`mcvesicle.probes`; too near: within 6 h / 2^14), the pressure zero far away;
    the level-set engine interpolates its grid (too near: within 3 cells; points from the
    box's centre, the pressure's constant fixed by its zero mean over the box)."""

    model_config = _STRICT
    points: tuple[tuple[Float, Float], ...] = Field(min_length=1)  # [x, y] in units of a


class WallGeometry(BaseModel):
    """Rigid walls that confine a suspension (``[walls]``); they drive the flow, so
    ``physics.flow`` is "none". Each geometry takes its own keys
    (:func:`mcvesicle.walls.couette`, :func:`mcvesicle.walls.channel`).

    ``geometry = "couette"``: the Couette cell, cylinders of ``inner_radius`` and
    ``outer_radius`` about the origin, the inner at rest and the outer turning clockwise
    so that the mean shear rate over the gap, Omega R2 / (R2 - R1), is ``shear_rate``
    (a vesicle tank-treads as in shear flow with the flow direction clockwise).

    ``geometry = "channel"``: a closed channel along x, ``length`` long and
    2 ``half_width`` wide, its corners rounded; through its ends the Poiseuille profile
    u = (shear_rate w / 2)(1 - (y / w)^2) e_x of wall shear rate ``shear_rate`` comes in
    and goes out. ``constriction`` c narrows it to the half-width (1 - c) w at x = 0 over
    a Gaussian of e-folding length w. Away from the ends (their disturbance decays over a
    few half-widths) the flow of the straight channel is Poiseuille's; ``length`` is at
    least 14 w.

    ``points``: nodes on the outer wall (a Couette cell's inner one gets them in proportion
    to its length, at least 32); None gives the walls the vesicles' node spacing,
    2 pi / ``numerics.points`` (:func:`mcvesicle.suspension.walls_of`).
    """

    model_config = _STRICT
    geometry: Literal["couette", "channel"]
    inner_radius: Float | None = Field(default=None, gt=0.0)
    outer_radius: Float | None = Field(default=None, gt=0.0)
    half_width: Float | None = Field(default=None, gt=0.0)
    length: Float | None = Field(default=None, gt=0.0)
    constriction: Float | None = Field(default=None, ge=0.0, le=0.8)
    shear_rate: Float = Field(default=1.0, gt=0.0)
    points: Int | None = Field(default=None, ge=16, le=8192)

    @model_validator(mode="after")
    def _keys_of_geometry(self) -> WallGeometry:
        own = {"couette": ("inner_radius", "outer_radius"),
               "channel": ("half_width", "length", "constriction")}
        for key in (k for g, keys in own.items() if g != self.geometry for k in keys):
            if getattr(self, key) is not None:
                raise ValueError(f"{key}: not a key of geometry '{self.geometry}' (its keys: "
                                 f"{', '.join(own[self.geometry])}, shear_rate, points)")
        for key in own[self.geometry]:
            if getattr(self, key) is None and key != "constriction":
                raise ValueError(f"{key}: required for geometry '{self.geometry}'")
        if self.geometry == "couette":
            r1, r2 = self.inner_radius, self.outer_radius
            assert r1 is not None and r2 is not None
            if r2 <= r1:
                raise ValueError(f"outer_radius ({r2}) must exceed inner_radius ({r1})")
        else:
            w, length = self.half_width, self.length
            assert w is not None and length is not None
            if length < 14.0 * w:
                raise ValueError(f"length ({length}) must be at least 14 half_width "
                                 f"({14.0 * w:g}): the ends' disturbance of the Poiseuille "
                                 f"flow decays over a few half-widths")
        if self.points is not None and self.points % 2:
            raise ValueError(f"points must be even, got {self.points}")
        return self

    @property
    def angular_velocity(self) -> float:
        """A Couette cell's outer cylinder's angular velocity (counter-clockwise positive)."""
        assert self.inner_radius is not None and self.outer_radius is not None
        return -self.shear_rate * (self.outer_radius - self.inner_radius) / self.outer_radius

    def wall_points(self, spacing: float) -> tuple[int, int]:
        """Nodes on the outer wall and on a Couette cell's inner one (0 for a channel):
        ``points``, or the node spacing given."""
        if self.geometry == "channel":
            assert self.half_width is not None and self.length is not None
            return self.points or 2 * math.ceil((self.length + 2.0 * self.half_width)
                                                / spacing), 0
        assert self.inner_radius is not None and self.outer_radius is not None
        outer = self.points or 2 * math.ceil(math.pi * self.outer_radius / spacing)
        inner = 2 * max(16, round(outer * self.inner_radius / self.outer_radius / 2))
        return outer, inner


class VesiclePhysics(BaseModel):
    """The [physics] keys a vesicle of a suspension may set for itself."""

    model_config = _STRICT
    reduced_area: Float | None = Field(default=None, gt=0.0, le=1.0)
    viscosity_ratio: Float | None = Field(default=None, gt=0.0)
    capillary: Float | None = Field(default=None, gt=0.0)


class VesicleInitial(BaseModel):
    """The [initial] keys a vesicle of a suspension may set for itself."""

    model_config = _STRICT
    kind: Literal["modes", "ellipse"] | None = None
    inclination: Float | None = None
    shape: tuple[FourierMode, ...] | None = None
    center: tuple[Float, Float] | None = None
    size: Float | None = Field(default=None, gt=0.0, le=100.0)


class Vesicle(BaseModel):
    """One ``[[vesicles]]`` entry: the keys in which this vesicle differs from the top-level
    tables, which give every vesicle's defaults. ``membrane`` replaces the top-level
    table whole."""

    model_config = _STRICT
    physics: VesiclePhysics = VesiclePhysics()
    membrane: Membrane | None = None
    initial: VesicleInitial = VesicleInitial()


class Fill(BaseModel):
    """Random placement (``[fill]``): vesicles drawn in turn from the ``[[vesicles]]``
    entries (or the top-level tables alone), at uniformly random centres and
    inclinations, none within ``clearance`` of another or of a wall.

    Between walls ``area_fraction`` of the fluid's area sets the number of vesicles; in
    unbounded flow ``count`` vesicles fill a square about the origin at that fraction.
    The same ``seed`` gives the same suspension."""

    model_config = _STRICT
    area_fraction: Float = Field(gt=0.0, le=0.5)
    seed: Int = Field(default=0, ge=0)
    count: Int | None = Field(default=None, ge=1, le=4096)
    clearance: Float = Field(default=0.2, ge=0.0, le=10.0)


class Paper(BaseModel):
    """The paper's own parameter set, expanded into the canonical form (never stored)."""

    model_config = _STRICT
    eps: Float = Field(gt=0.0, lt=0.8)
    Q: Float = Field(default=3.0, gt=0.0)
    C: Float = Field(gt=0.0)
    lambda_: Float = Field(default=1.0, gt=0.0, alias="lambda")
    kappa_bar: Float | None = None
    kappa_bar_over_C: Float | None = None
    zeta_bar: Float = 0.0
    H0: Float = 0.0
    M: Int = Field(default=2, ge=1, le=512)

    @model_validator(mode="after")
    def _kappa(self) -> Paper:
        if (self.kappa_bar is None) == (self.kappa_bar_over_C is None):
            raise ValueError("give exactly one of kappa_bar and kappa_bar_over_C")
        if 1.5 * (self.eps * self.Q) ** 2 >= 1.0:
            raise ValueError(
                f"eps*Q = {self.eps * self.Q:.4g} gives reduced_area <= 0; need eps*Q < 0.8165"
            )
        return self

    @property
    def kappa(self) -> float:
        if self.kappa_bar is not None:
            return self.kappa_bar
        assert self.kappa_bar_over_C is not None  # the validator requires exactly one
        return self.kappa_bar_over_C * self.C

    def canonical(self) -> dict[str, Any]:
        """The [physics] and [membrane] tables this parameter set stands for."""
        eps = self.eps
        bending = []
        if self.kappa != 0.0:
            bending.append(
                {"mode": self.M, "amplitude": par.amplitude_from_paper(eps, self.kappa)}
            )
        sc_modes = []
        if self.zeta_bar != 0.0:
            sc_modes.append(
                {"mode": self.M, "amplitude": par.amplitude_from_paper(eps, self.zeta_bar)}
            )
        return {
            "physics": {
                "reduced_area": par.reduced_area_from_eps(eps, self.Q),
                "viscosity_ratio": self.lambda_,
                "capillary": par.capillary_from_paper(eps, self.C),
            },
            "membrane": {
                "bending": bending,
                "spontaneous_curvature": {"mean": self.H0, "modes": sc_modes},
            },
        }


class Config(BaseModel):
    """A whole run: engine, physics, membrane, initial state, numerics, output.

    A suspension (boundary-integral engine) adds ``[[vesicles]]`` entries, each the keys in
    which one vesicle differs from the top-level tables, ``[walls]``, ``[fill]`` (random
    placement) and ``[contact]``; :meth:`vesicle` gives one vesicle's own configuration.
    """

    model_config = _STRICT
    engine: Literal["theory", "bim", "levelset"] = "theory"
    physics: Physics
    membrane: Membrane = Membrane()
    initial: Initial = Initial()
    numerics: Numerics = Numerics()
    levelset: LevelSet = LevelSet()
    output: Output = Output()
    vesicles: tuple[Vesicle, ...] = ()
    walls: WallGeometry | None = None
    fill: Fill | None = None
    contact: Contact = Contact()
    probes: Probes | None = None
    # the [paper] table this configuration was expanded from, if any (for replace())
    _paper: dict[str, Any] | None = PrivateAttr(default=None)

    def __eq__(self, other: object) -> bool:
        # equal when the runs are: the [paper] table a configuration came from is not compared
        if not isinstance(other, Config):
            return NotImplemented
        return self.__dict__ == other.__dict__

    def __hash__(self) -> int:
        return hash(self.to_toml())

    @model_validator(mode="wrap")
    @classmethod
    def _expand_paper(cls, data: Any, handler: ValidatorFunctionWrapHandler) -> Config:
        if not isinstance(data, dict) or "paper" not in data:
            return handler(data)  # type: ignore[no-any-return]
        data = dict(data)
        clash = [k for k in ("physics", "membrane") if k in data]
        if clash:
            raise ValueError(f"give either [paper] or [{clash[0]}], not both")
        table = data.pop("paper")
        try:
            paper = Paper.model_validate(table)
        except ValidationError as err:  # locate the error inside the [paper] table
            raise ValueError(_format_error(err, ("paper",))) from None
        data.update(paper.canonical())
        config: Config = handler(data)
        config._paper = dict(table)
        return config

    @model_validator(mode="after")
    def _initial_kind(self) -> Config:
        if "kind" not in self.initial.model_fields_set:
            kind = default_kind(self.physics.reduced_area)
            if kind != self.initial.kind:
                initial = self.initial.model_copy(update={"kind": kind})
                initial.model_fields_set.discard("kind")  # chosen, not given: replace() rechooses
                object.__setattr__(self, "initial", initial)
        return self

    @property
    def is_suspension(self) -> bool:
        """Whether this is a suspension: [[vesicles]], [walls] or [fill]
        (:mod:`mcvesicle.suspension`)."""
        return bool(self.vesicles) or self.walls is not None or self.fill is not None

    def vesicle(self, entry: Vesicle | None = None, **initial: Any) -> Config:
        """One vesicle's own configuration: the top-level tables with ``entry``'s keys and
        the ``initial`` keys (``center``, ``inclination``) over them, without the
        suspension's tables."""
        data = self.model_dump(mode="json", exclude_none=True)
        for key in ("vesicles", "walls", "fill"):
            data.pop(key, None)
        if "kind" not in self.initial.model_fields_set:  # chosen by reduced_area: choose again
            del data["initial"]["kind"]
        if entry is not None:
            own = entry.model_dump(mode="json", exclude_none=True)
            data["physics"].update(own["physics"])
            data["initial"].update(own["initial"])
            if "membrane" in own:
                data["membrane"] = own["membrane"]
        data["initial"].update(initial)
        return parse_config(data)

    @model_validator(mode="after")
    def _suspension(self) -> Config:
        if not self.is_suspension:
            return self
        if self.engine != "bim":
            raise ValueError("engine: a suspension ([[vesicles]], [walls] or [fill]) runs on "
                             "the boundary-integral engine, 'bim'")
        if self.walls is not None and self.physics.flow != "none":
            raise ValueError("physics.flow: with [walls] the walls drive the flow; set 'none'")
        if self.fill is None:
            if len(self.vesicles) < (1 if self.walls is not None else 2):
                raise ValueError("vesicles: a suspension without [fill] needs at least two "
                                 "[[vesicles]] entries, or one and [walls]")
            missing = [i for i, v in enumerate(self.vesicles) if v.initial.center is None]
            if missing:
                raise ValueError(f"vesicles.{missing[0]}.initial.center: each vesicle needs "
                                 f"its centre (or give [fill] to place them at random)")
        else:
            placed = [i for i, v in enumerate(self.vesicles) if v.initial.center is not None]
            if placed:
                raise ValueError(f"vesicles.{placed[0]}.initial.center: [fill] places the "
                                 f"vesicles; give no centre")
            if self.walls is None and self.fill.count is None:
                raise ValueError("fill.count: without [walls] give the number of vesicles")
            if self.walls is not None and self.fill.count is not None:
                raise ValueError("fill.count: between walls fill.area_fraction sets the number "
                                 "of vesicles; give no count")
            if self.fill.clearance < self.contact.range:
                raise ValueError(f"fill.clearance ({self.fill.clearance:g}) must be at least "
                                 f"contact.range ({self.contact.range:g})")
        for i, entry in enumerate(self.vesicles or (None,)):
            try:
                self.vesicle(entry)
            except ConfigError as err:
                where = f"vesicles.{i}." if entry is not None else ""
                raise ValueError(f"{where}{err}") from None
        return self

    @model_validator(mode="after")
    def _engine_specific(self) -> Config:
        if self.probes is not None and self.engine == "theory":
            raise ValueError("probes: the theory has no flow field; set engine = 'bim' or "
                             "'levelset'")
        if self.probes is not None and self.engine == "levelset":
            height = self.levelset.box[1]
            for i, (_, y) in enumerate(self.probes.points):
                if not abs(y) < height / 2:
                    raise ValueError(f"probes.points.{i}: y must lie inside the box, "
                                     f"|y| < {height / 2:g} (levelset.box)")
        if self.probes is not None and self.walls is not None:
            raise ValueError("probes: not with [walls] (the walls' flow at the probes is not "
                             "evaluated)")
        if self.initial.size != 1.0 and self.engine != "bim":
            raise ValueError("initial.size: only the boundary-integral engine takes a size; "
                             "a vesicle's own a is the unit")
        if self.engine == "bim":
            if self.physics.reduced_area >= 1.0:
                raise ValueError(
                    "physics.reduced_area: the boundary-integral engine needs a value below 1 "
                    "(an exact circle is degenerate: tension cannot stop a mode-2 deformation "
                    "at zero excess length)"
                )
            top = self.highest_mode
            if 2 * top + 2 > self.numerics.points:
                raise ValueError(
                    f"numerics.points ({self.numerics.points}) cannot resolve mode {top}: "
                    f"need at least {2 * top + 2}"
                )
        if self.engine == "levelset":
            self._levelset_specific()
        if self.engine in ("bim", "levelset") and self.initial.kind == "modes":
            self._modes_reachable()
        if self.engine == "theory":
            if self.physics.flow != "shear":
                raise ValueError("physics.flow: the theory engine supports only 'shear'")
            if self.physics.reduced_area >= 1.0:
                raise ValueError("physics.reduced_area: the theory needs a value below 1")
            top = self.highest_mode
            if self.numerics.modes is not None and self.numerics.modes < top:
                raise ValueError(
                    f"numerics.modes ({self.numerics.modes}) must be >= the highest mode used "
                    f"({top})"
                )
        return self

    def _modes_reachable(self) -> None:
        from .geometry import shape_with_reduced_area
        direction = self.initial.modes_direction()
        try:
            shape_with_reduced_area(self.physics.reduced_area, direction, 256)
        except ValueError as err:
            raise ValueError(f"initial.kind: the 'modes' shape {err}; use kind = 'ellipse', "
                             f"which reaches any reduced area") from None

    def _levelset_specific(self) -> None:
        if self.physics.reduced_area >= 1.0:
            raise ValueError("physics.reduced_area: the level-set engine needs a value below 1 "
                             "(as the boundary-integral engine)")
        if self.physics.flow not in ("shear", "none"):
            raise ValueError("physics.flow: the level-set engine supports 'shear' (moving "
                             "walls) and 'none'")
        # numerics.order is the boundary-integral engine's; this engine's scheme is
        # levelset.order, recorded in its output. A non-default point count, though, would
        # be silently ignored.
        if self.numerics.points != Numerics.model_fields["points"].default:
            raise ValueError("numerics.points: the level-set engine samples the membrane at "
                             "one point per two cells; set levelset.cells instead")
        top = self.highest_mode
        if 2 * top + 2 > self.levelset.membrane_points:
            raise ValueError(f"levelset.cells ({self.levelset.cells}) cannot resolve mode "
                             f"{top} on the membrane: it has "
                             f"{self.levelset.membrane_points} points")
        height = self.levelset.box[1]
        cy = self.initial.center[1]
        if abs(cy) + 1.5 > height / 2:
            raise ValueError(f"initial.center: the vesicle must start at least 1.5 from the "
                             f"walls (box height {height:g}), got y = {cy:g}")

    @property
    def theory_modes(self) -> int:
        """Shape modes the theory engine carries: the configured number or a safe default."""
        if self.numerics.modes is not None:
            return self.numerics.modes
        return max(6, self.highest_mode + 2)

    @property
    def highest_mode(self) -> int:
        """The highest Fourier mode of the material fields and the initial shape (at least 2)."""
        return max([self.membrane.max_mode] + [m.mode for m in self.initial.shape] + [2])

    def to_toml(self) -> str:
        """The canonical configuration as TOML (reads back to an equal Config); the
        ``[contact]`` table only for a suspension, where it acts."""
        skip = None if self.is_suspension else {"contact"}
        return tomli_w.dumps(self.model_dump(mode="json", exclude_none=True, exclude=skip))

    def replace(self, updates: dict[str, Any]) -> Config:
        """A copy with dotted keys replaced, e.g. {"physics.viscosity_ratio": 2.0}.

        ``paper.*`` keys replace entries of the ``[paper]`` table the configuration was
        read from, which is then expanded again:

        >>> base = parse_config({"paper": {"eps": 0.01, "C": 1.0, "kappa_bar_over_C": 0.8}})
        >>> base.replace({"paper.kappa_bar_over_C": 1.2}).membrane.bending[0].amplitude
        0.012
        """
        data = self.model_dump(mode="json", exclude_none=True)
        if "kind" not in self.initial.model_fields_set:  # chosen by reduced_area: choose again
            del data["initial"]["kind"]
        if any(key.split(".", 1)[0] == "paper" for key in updates):
            if self._paper is None:
                first = next(key for key in updates if key.split(".", 1)[0] == "paper")
                raise ConfigError(first, "this configuration has no [paper] table; replace "
                                  "physics.* and membrane.* keys instead")
            del data["physics"], data["membrane"]  # what the [paper] table expands to
            data["paper"] = dict(self._paper)
        for dotted, value in updates.items():
            node = data
            *head, last = dotted.split(".")
            for key in head:
                node = node.setdefault(key, {})
            node[last] = value
        config = parse_config(data)
        tops = {key.split(".", 1)[0] for key in updates}
        if self._paper is not None and not tops & {"paper", "physics", "membrane"}:
            config._paper = dict(self._paper)  # still what the [paper] table expands to
        return config


def _keys(model: str, loc: tuple[int | str, ...]) -> list[str]:
    """The keys of the table at loc inside the model named ``model`` (Config or Paper)."""
    node: Any = {"Config": Config, "Paper": Paper}.get(model)
    for key in loc:
        field = node.model_fields.get(key) if node is not None else None
        node = field.annotation if field is not None else None
        if not (isinstance(node, type) and issubclass(node, BaseModel)):
            return []
    return [f.alias or name for name, f in node.model_fields.items()] if node else []


def _format_error(err: ValidationError, prefix: tuple[str, ...] = ()) -> str:
    """One line for the first error, an unknown key before anything else: a misspelt
    required key is then named, with the key it may stand for, not reported missing."""
    errors = err.errors()
    unknown = [e for e in errors if e["type"] == "extra_forbidden"]
    first = unknown[0] if unknown else errors[0]
    loc = ".".join(str(p) for p in (*prefix, *first["loc"]))
    msg = first["msg"].removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
        parent = first["loc"][:-1]
        missing = [str(e["loc"][-1]) for e in errors
                   if e["type"] == "missing" and e["loc"][:-1] == parent]
        close = (difflib.get_close_matches(str(first["loc"][-1]), missing, n=1)
                 or difflib.get_close_matches(str(first["loc"][-1]),
                                              _keys(err.title, parent), n=1))
        if close:
            msg = f"unknown key (did you mean {close[0]}?)"
    elif first["type"] == "missing":
        msg = "required field is missing"
    got = first.get("input")
    if first["type"] not in ("missing", "extra_forbidden") and not isinstance(got, dict):
        msg = f"{msg} (got {got!r})"
    return f"{loc}: {msg}" if loc else msg


def parse_config(data: dict[str, Any]) -> Config:
    """Validate a configuration mapping; raise ConfigError with a one-line message."""
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError("", _format_error(err)) from None


def read_toml(path: str | Path, what: str = "configuration file") -> dict[str, Any]:
    """The table of a TOML file; ConfigError (one line) if it is missing or malformed."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), f"no such {what}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(str(path), f"malformed TOML: {err}") from None


def load_config(path: str | Path) -> Config:
    """Read and validate a TOML configuration file."""
    return parse_config(read_toml(path))
