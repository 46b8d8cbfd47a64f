"""The study file: a YAML mapping describing one analysis, validated into a `Study`.

A study file looks like this (every key except ``name`` is optional; shown values are defaults
unless marked)::

    name: paper                 # required; output goes to <output.folder>/<name>/
    description: free text      # optional
    top:                        # the physical top (ranges from tippe_bif.model.parameters)
      alpha: 0.2                #   a/R,        in (0, 1)
      mu: 2.25                  #   m R^2 / A,  in (0, inf)
      rho: 0.07                 #   sigma/R,    in [0, 1)
      eps: 0.05                 #   friction,   in [0, inf)
    models: [viscous, dry, contensou]     # subset of MODEL_NAMES, no repeats
    lambdas: [0.6, 0.9, 1.1, 1.5]         # per-lambda analyses; each in (0, 2]   (no default)
    lambda_range: {min: 0.6, max: 1.5, points: 91}   # or step: 0.01 instead of points (no default)
    window: {W_min: -5, W_max: 5, theta_min: 0.05, theta_max: 3.0916}   # theta_max default pi - 0.05
    compute: [phase_portraits, comparison]   # or a mapping {phase_portraits: true, ...}
    lambda_continuation: {jellett_L: [0.5, 1.0]}   # needed by compute.lambda_continuation
    parameter_chart: {x: {name: alpha, min: 0.005, max: 0.5, n: 41}, y: {name: lam, ...}, L: null}
                                # the classification over a plane of two top parameters (compute.parameter_chart)
    numerics:
      grid: [81, 81]            # (nW, ntheta) sample grid of the (W, theta) window
      ds: null                  # continuation step control (null: adaptive defaults), ds_min <= ds <= ds_max
      ds_min: null
      ds_max: null
      max_points: null
      amplitude: paper          # paper | theta | energy | action
    output: {folder: results, formats: [png, pdf], dpi: 150}
    execution: {workers: 2, scheduler: "tcp://host:8786"}   # optional: where the work units run (default:
                                # all local cores; workers: 1 = in-process; scheduler: a Dask cluster);
                                # the command line's --workers / --scheduler take precedence; retries: 1
                                # (default) = a unit whose worker process died is run once more

At least one of ``lambdas`` and ``lambda_range`` is required.  ``compute`` lists the outputs;
items left unset get a default that depends on what the study provides:

* per-lambda items ``phase_portraits``, ``equilibria``, ``nutation_boundaries``: on when
  ``lambdas`` is given; ``comparison``: on when ``lambdas`` is given and there are >= 2 models;
* ``stability_chart``: on when ``lambda_range`` is given;
* ``lambda_continuation``: on when ``lambda_range`` and ``lambda_continuation.jellett_L`` are given;
* ``validation`` (full simulations, expensive): off;
* ``boundary_topology`` (transitions of the nutation boundaries over ``lambda_range``): off; needs ``lambda_range``.
* ``outcome_map`` (full simulations, one per map cell): on when the ``outcome_map`` section is given; a study
  with only an outcome map needs neither ``lambdas`` nor ``lambda_range``.
* ``parameter_chart`` (the classification of tops over a plane of two parameters): on when the ``parameter_chart``
  section is given; like the outcome map it needs neither ``lambdas`` nor ``lambda_range``.

With the list form, exactly the listed items are on.  Asking for an item whose input is missing is
an error (e.g. ``compute.lambda_continuation`` without ``lambda_range``).

Unknown keys are errors (with a "did you mean" suggestion); numbers are not parsed from strings,
booleans are not numbers, integers are accepted where a real number is expected.
"""

from __future__ import annotations

import math
import re
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from tippe_bif.model.friction import MODEL_NAMES
from tippe_bif.model.parameters import DEFAULT_WINDOW, ParameterError, check_parameter, describe_range

SLUG_PATTERN = r"^[A-Za-z0-9](?:[A-Za-z0-9_.-]{0,62}[A-Za-z0-9])?$"
AMPLITUDES = ("paper", "theta", "energy", "action")
FORMATS = ("png", "pdf")
PAGE_FORMAT = "html"  # not a figure format: the explorer page results/<name>/index.html (tippe_bif.explorer)
PER_LAMBDA_ITEMS = (
    "phase_portraits",
    "equilibria",
    "nutation_boundaries",
    "comparison",
    "validation",
    "friction_models",
)
RANGE_ITEMS = ("lambda_continuation", "stability_chart", "boundary_topology")
COMPUTE_ITEMS = (
    "phase_portraits",
    "equilibria",
    "nutation_boundaries",
    "lambda_continuation",
    "stability_chart",
    "comparison",
    "validation",
    "boundary_topology",
    "friction_models",
    "outcome_map",
    "parameter_chart",
)
# the compute items that continue curves with step control of their own (numerics.ds etc. would not reach them)
OWN_STEP_CONTROL_ITEMS = ("boundary_topology", "friction_models", "parameter_chart")
# the compute items whose continuations take numerics.ds, ds_min, ds_max, max_points: all others but the map
CURVE_ITEMS = tuple(item for item in COMPUTE_ITEMS if item not in (*OWN_STEP_CONTROL_ITEMS, "outcome_map"))
GRID_LIMITS = (3, 2001)
DPI_LIMITS = (20, 1200)
MAX_POINTS_LIMIT = 1_000_000


def _check_physical(name: str, value: float) -> float:
    """check_parameter with the schema's message style: 'must be in (0, 1); got 1.5'."""
    try:
        return check_parameter(name, value)
    except ParameterError:
        raise ValueError(f"must be in {describe_range(name)}; got {value!r}") from None


def _positive_or_none(value: float | None, or_else: str = "") -> float | None:
    """A positive finite number, or None (a key left to its default)."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ValueError(f"must be a number in (0, inf){or_else}; got {value!r}")
    return value


def _check_finite(value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"must be a finite number; got {value!r}")
    return value


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class PhysicalTopSpec(_Section):
    """A top in SI units (see tippe_bif.model.physical): the alternative to the dimensionless keys of `top`."""

    radius: float  # m
    com_offset: float  # m, centre of mass below the sphere's centre
    mass: float  # kg
    A: float  # kg m^2, transverse principal moment (about the centre of mass unless moments_about says otherwise)
    C: float  # kg m^2, axial principal moment
    moments_about: Literal["centre_of_mass", "sphere_centre"] = "centre_of_mass"
    friction_coefficient: float | None = None  # dry and Contensou laws
    viscous_coefficient: float | None = None  # s/m, the viscous law f = -e n v_P
    contact_radius: float | None = None  # m, the Contensou laws' contact disc
    g: float = 9.81  # m/s^2
    # without contact_radius: the Hertz radius from the effective modulus (Pa) or from both bodies' materials
    effective_modulus: float | None = None
    youngs_modulus: float | None = None  # Pa, the top
    poisson_ratio: float | None = None
    table_youngs_modulus: float | None = None  # Pa
    table_poisson_ratio: float | None = None

    def build(self):
        import warnings

        from tippe_bif.model.physical import from_physical

        with warnings.catch_warnings():  # a study says it once itself (run.json notes and the console, runner.py)
            warnings.simplefilter("ignore", UserWarning)
            return from_physical(**self.model_dump())


_PHYSICAL_KEY = {
    "radius": "radius",
    "com_offset": "com_offset",
    "mass": "mass",
    "A": "A",
    "C": "C",
    "A_centre": "A",
    "C_centre": "C",
    "C/A": "C",
    "m": "A",
    "friction_coefficient": "friction_coefficient",
    "viscous_coefficient": "viscous_coefficient",
    "contact_radius": "contact_radius",
    "g": "g",
    "effective_modulus": "effective_modulus",
    "youngs_modulus": "youngs_modulus",
    "poisson_ratio": "poisson_ratio",
    "table_youngs_modulus": "table_youngs_modulus",
    "table_poisson_ratio": "table_poisson_ratio",
    "load": "mass",
}


class Top(_Section):
    """The top: dimensionless parameters (lam is given per analysis by lambdas/lambda_range), or `physical`.

    With `physical` (SI units) the dimensionless keys are derived from it and must not be given; lam is then
    C/A of that top, eps depends on the law (`eps_for`).
    """

    alpha: float = 0.2
    mu: float = 2.25
    rho: float = 0.07
    eps: float = 0.05
    physical: PhysicalTopSpec | None = None

    @field_validator("alpha", "mu", "rho", "eps")
    @classmethod
    def _in_range(cls, v, info):
        return _check_physical(info.field_name, v)

    @model_validator(mode="after")
    def _from_physical(self):
        if self.physical is None:
            return self
        both = sorted(set(self.model_fields_set) & {"alpha", "mu", "rho", "eps"})
        if both:
            raise _KeyError(
                both[0], "give either top.physical (SI units) or the dimensionless keys alpha, mu, rho, eps, not both"
            )
        try:
            phys = self.physical.build()
        except ValueError as exc:
            message = str(exc)
            quantity = message.split(" ", 1)[0]
            raise _KeyError(f"physical.{_PHYSICAL_KEY.get(quantity, quantity)}", message) from None
        object.__setattr__(self, "alpha", phys.alpha)
        object.__setattr__(self, "mu", phys.mu)
        object.__setattr__(self, "rho", phys.rho)
        object.__setattr__(self, "eps", phys.eps)
        return self

    def physical_top(self):
        """The PhysicalTop (tippe_bif.model.physical), or None for a dimensionless top."""
        return None if self.physical is None else self.physical.build()

    def eps_for(self, model: str) -> float:
        """eps of the friction law `model`: `eps` for a dimensionless top, the law's own for a physical one."""
        phys = self.physical_top()
        return self.eps if phys is None else phys.eps_for(model)


class LambdaRange(_Section):
    """lambda interval [min, max] for lambda-continuation, sampled by `points` or by `step`."""

    min: float
    max: float
    points: int | None = None
    step: float | None = None

    @field_validator("min", "max")
    @classmethod
    def _lam(cls, v):
        return _check_physical("lam", v)

    @field_validator("points")
    @classmethod
    def _points(cls, v):
        if v is not None and not 2 <= v <= MAX_POINTS_LIMIT:
            raise ValueError(f"must be an integer in [2, {MAX_POINTS_LIMIT}]; got {v!r}")
        return v

    @field_validator("step")
    @classmethod
    def _step(cls, v):
        return _positive_or_none(v)

    @model_validator(mode="after")
    def _consistent(self):
        if not self.min < self.max:
            raise _KeyError("max", f"must be greater than min = {self.min!r}; got {self.max!r}")
        if self.points is not None and self.step is not None:
            raise _KeyError("step", "give either 'points' or 'step', not both")
        if self.step is not None:
            if self.step > self.max - self.min:
                raise _KeyError("step", f"must be in (0, max - min] = (0, {self.max - self.min:g}]; got {self.step!r}")
            if (self.max - self.min) / self.step + 1 > MAX_POINTS_LIMIT:
                raise _KeyError("step", f"gives more than {MAX_POINTS_LIMIT} points; got {self.step!r}")
        return self

    def values(self) -> list[float]:
        """The sample points, both ends included (with `step`, max is included when it lands on the grid)."""
        if self.step is not None:
            n = int(math.floor((self.max - self.min) / self.step + 1e-9)) + 1
            vals = [self.min + i * self.step for i in range(n)]
        else:
            n = self.points if self.points is not None else 91
            vals = [self.min + (self.max - self.min) * i / (n - 1) for i in range(n)]
        return [round(v, 12) for v in vals]


class Window(_Section):
    """The rectangle of the (W, theta) plane that the analyses look at."""

    W_min: float = DEFAULT_WINDOW[0]
    W_max: float = DEFAULT_WINDOW[1]
    theta_min: float = DEFAULT_WINDOW[2]
    theta_max: float = DEFAULT_WINDOW[3]

    @field_validator("W_min", "W_max")
    @classmethod
    def _finite(cls, v):
        return _check_finite(v)

    @field_validator("theta_min", "theta_max")
    @classmethod
    def _theta(cls, v):
        if not 0.0 <= v <= math.pi:
            raise ValueError(f"must be in [0, pi] = [0, {math.pi:.6g}]; got {v!r}")
        return v

    @model_validator(mode="after")
    def _ordered(self):
        if not self.W_min < self.W_max:
            raise _KeyError("W_max", f"must be greater than W_min = {self.W_min!r}; got {self.W_max!r}")
        if not self.theta_min < self.theta_max:
            raise _KeyError("theta_max", f"must be greater than theta_min = {self.theta_min!r}; got {self.theta_max!r}")
        return self

    def as_tuple(self) -> tuple[float, float, float, float]:
        """(W_min, W_max, theta_min, theta_max): the form passed to the physics functions."""
        return (self.W_min, self.W_max, self.theta_min, self.theta_max)


class Compute(_Section):
    """Which outputs to produce.  None = not set by the user; Study resolves it to a default."""

    phase_portraits: bool | None = None
    equilibria: bool | None = None
    nutation_boundaries: bool | None = None
    lambda_continuation: bool | None = None
    stability_chart: bool | None = None
    comparison: bool | None = None
    validation: bool | None = None
    boundary_topology: bool | None = None
    friction_models: bool | None = None  # the Pade against the exact Contensou law (products/friction_models)
    outcome_map: bool | None = None
    parameter_chart: bool | None = None  # the classification of tops in a parameter plane (products/parameter_chart)

    @model_validator(mode="before")
    @classmethod
    def _from_list(cls, data):
        if isinstance(data, list):
            out = {}
            for i, item in enumerate(data):
                if not isinstance(item, str):
                    raise _KeyError(f"[{i}]", f"expected an output name; got {_short(item)}", join="")
                if item not in COMPUTE_ITEMS:
                    raise _KeyError(
                        f"[{i}]",
                        f"unknown output {item!r}{_did_you_mean(item, COMPUTE_ITEMS)}; "
                        f"allowed: {', '.join(COMPUTE_ITEMS)}",
                        join="",
                    )
                if item in out:
                    raise _KeyError(f"[{i}]", f"{item!r} is listed twice", join="")
                out[item] = True
            return {k: (k in out) for k in COMPUTE_ITEMS}
        return data

    def enabled(self) -> list[str]:
        return [k for k in COMPUTE_ITEMS if getattr(self, k)]


class ValidationStart(_Section):
    """One start of the validation: the regular precession (W, theta) with a nutation of theta-amplitude c."""

    W: float
    theta: float
    c: float

    @field_validator("W")
    @classmethod
    def _W(cls, v):
        if not (math.isfinite(v) and v != 0):
            raise ValueError(f"must be a finite nonzero number (the slow variables are singular at W = 0); got {v!r}")
        return v

    @field_validator("theta")
    @classmethod
    def _theta(cls, v):
        if not (math.isfinite(v) and 0 < v < math.pi):
            raise ValueError(f"must be in (0, pi) (the vertical states are singular); got {v!r}")
        return v

    @field_validator("c")
    @classmethod
    def _c(cls, v):
        if not (math.isfinite(v) and 0 < v < 1):
            raise ValueError(f"must be in (0, 1) (a small nutation amplitude, rad); got {v!r}")
        return v


class Validation(_Section):
    """Choices of the validation item: its starts (default: three spread over the window) and length."""

    starts: list[ValidationStart] | None = Field(None, min_length=1, max_length=20)
    t_max: float | None = None  # length of each run in tau; default 3/eps

    @field_validator("t_max")
    @classmethod
    def _t_max(cls, v):
        return _positive_or_none(v)


class LambdaContinuation(_Section):
    """Jellett constants L at which the rolling family is continued in lambda."""

    jellett_L: list[float] = Field(min_length=1)

    @field_validator("jellett_L")
    @classmethod
    def _finite_unique(cls, v):
        for i, x in enumerate(v):
            if not math.isfinite(x):
                raise _KeyError(f"[{i}]", f"must be a finite number; got {x!r}", join="")
        if len(set(v)) != len(v):
            raise ValueError("values must not repeat")
        return v


class Numerics(_Section):
    grid: list[int] = Field(default_factory=lambda: [81, 81], min_length=2, max_length=2)
    # Step control of every continuation the study runs (None: the adaptive defaults of tippe_bif.analysis.curves).
    # Steps are in the continuation's scaled arclength: grid cells for curves in the (W, theta) window, the
    # scaled (W, cos theta, lam) for lam-continuation and the stability chart's loci.
    ds: float | None = None
    ds_min: float | None = None
    ds_max: float | None = None
    max_points: int | None = None
    amplitude: Literal["paper", "theta", "energy", "action"] = "paper"

    @field_validator("grid")
    @classmethod
    def _grid(cls, v):
        lo, hi = GRID_LIMITS
        for i, n in enumerate(v):
            if not lo <= n <= hi:
                raise _KeyError(f"[{i}]", f"must be an integer in [{lo}, {hi}]; got {n!r}", join="")
        return v

    @field_validator("ds", "ds_min", "ds_max")
    @classmethod
    def _positive(cls, v):
        return _positive_or_none(v)

    @field_validator("max_points")
    @classmethod
    def _max_points(cls, v):
        if v is not None and not 1 <= v <= MAX_POINTS_LIMIT:
            raise ValueError(f"must be an integer in [1, {MAX_POINTS_LIMIT}]; got {v!r}")
        return v

    @model_validator(mode="after")
    def _steps(self):
        lo, hi = self.ds_min, self.ds_max
        if lo is not None and hi is not None and not lo <= hi:
            raise _KeyError("ds_max", f"must be >= ds_min = {lo!r}; got {hi!r}")
        if self.ds is not None and not ((lo is None or lo <= self.ds) and (hi is None or self.ds <= hi)):
            raise _KeyError("ds", f"must be in [ds_min, ds_max] = [{lo!r}, {hi!r}]; got {self.ds!r}")
        return self

    def step_control(self) -> dict[str, float]:
        """The continuation step control the study sets (keys of tippe_bif.analysis.curves.STEP_CONTROL_KEYS)."""
        names = {"ds": "initial_step", "ds_min": "min_step", "ds_max": "max_step", "max_points": "max_points"}
        return {names[k]: getattr(self, k) for k in names if getattr(self, k) is not None}


class Output(_Section):
    folder: str = Field("results", min_length=1)
    formats: list[Literal["png", "pdf", "html"]] = Field(default_factory=lambda: list(FORMATS), min_length=1)  # type: ignore[arg-type]
    dpi: int = 150

    @field_validator("folder")
    @classmethod
    def _folder(cls, v):
        if "\x00" in v or not v.strip():
            raise ValueError(f"must be a folder path; got {v!r}")
        return v

    @field_validator("formats")
    @classmethod
    def _unique(cls, v):
        if len(set(v)) != len(v):
            raise ValueError(f"formats must not repeat; got {v!r}")
        return v

    @field_validator("dpi")
    @classmethod
    def _dpi(cls, v):
        lo, hi = DPI_LIMITS
        if not lo <= v <= hi:
            raise ValueError(f"must be an integer in [{lo}, {hi}]; got {v!r}")
        return v


class Execution(_Section):
    """Where the work units run; changes nothing in the results (CSVs are byte-identical whatever is chosen)."""

    workers: int | None = None
    scheduler: str | None = None
    retries: int = 1  # times a work unit is run again after its worker process died (Dask: also after it raised)

    @field_validator("retries")
    @classmethod
    def _retries(cls, v):
        if v < 0:
            raise ValueError(f"must be an integer >= 0 (0 = a dead worker fails the run); got {v!r}")
        return v

    @field_validator("workers")
    @classmethod
    def _workers(cls, v):
        if v is not None and v < 1:
            raise ValueError(f"must be an integer >= 1 (1 = in-process); got {v!r}")
        return v

    @field_validator("scheduler")
    @classmethod
    def _scheduler(cls, v):
        if v is not None and (not v.strip() or any(ch.isspace() for ch in v)):
            raise ValueError(f"must be a Dask scheduler address such as tcp://host:8786; got {v!r}")
        return v


MAP_AXIS_NAMES = ("lam", "spin", "tilt", "eps", "alpha", "spin_rpm", "tilt_deg")
PHYSICAL_AXIS_NAMES = ("spin_rpm", "tilt_deg")  # a top given in SI units (top.physical) only
MAP_CELLS_LIMIT = 1_000_000


class MapAxis(_Section):
    """One axis of an outcome map: `n` evenly spaced values of `name` from `min` to `max` (both included)."""

    name: Literal["lam", "spin", "tilt", "eps", "alpha", "spin_rpm", "tilt_deg"]
    min: float
    max: float
    n: int

    @field_validator("min", "max")
    @classmethod
    def _finite_end(cls, v):
        return _check_finite(v)

    @field_validator("n")
    @classmethod
    def _n(cls, v):
        if not 1 <= v <= 10_000:
            raise ValueError(f"must be an integer in [1, 10000]; got {v!r}")
        return v

    @model_validator(mode="after")
    def _range(self):
        if not self.min <= self.max:
            raise _KeyError("max", f"must be >= min = {self.min!r}; got {self.max!r}")
        if self.n > 1 and self.min == self.max:
            raise _KeyError("max", f"must be greater than min = {self.min!r} when n > 1")
        for end in ("min", "max"):
            value = getattr(self, end)
            if self.name in ("spin", "spin_rpm"):
                continue
            if self.name == "tilt_deg":
                if not 0 < value < 180:
                    raise _KeyError(end, f"tilt_deg must be in (0, 180) degrees; got {value!r}")
                continue
            if self.name == "tilt":
                if not 0 < value < math.pi:
                    raise _KeyError(end, f"tilt must be in (0, pi) rad; got {value!r}")
                continue
            try:
                check_parameter(self.name, value)
            except ParameterError as exc:
                raise _KeyError(end, str(exc)) from None
        return self

    def values(self) -> list[float]:
        if self.n == 1:
            return [float(self.min)]
        return [round(self.min + (self.max - self.min) * i / (self.n - 1), 12) for i in range(self.n)]


REFINE_LEVELS_LIMIT = 6


class Refine(_Section):
    """Adaptive refinement of an outcome map: split the cells whose corners disagree, `levels` times."""

    levels: int

    @field_validator("levels")
    @classmethod
    def _levels(cls, v):
        if not 0 <= v <= REFINE_LEVELS_LIMIT:
            raise ValueError(f"must be an integer in [0, {REFINE_LEVELS_LIMIT}]; got {v!r}")
        return v


def _exact_dry() -> list[float | None]:
    return [None]


class OutcomeMap(_Section):
    """The outcome map: two axes (any two of MAP_AXIS_NAMES), the launch tilt, t_max, the dry law's deltas and
    the optional adaptive refinement."""

    x: MapAxis
    y: MapAxis
    tilt: float = 0.05
    spin: float | None = None  # launch spin when spin is not an axis (null: invert's default spin at each lam)
    t_max: float | None = None
    # null: exact Coulomb friction (stick-slip with located events); a number: the dry law regularised at that delta
    dry_deltas: list[float | None] = Field(default_factory=_exact_dry, min_length=1)
    refine: Refine | None = None

    @field_validator("spin")
    @classmethod
    def _spin(cls, v):
        return _positive_or_none(v, " or null (the default spin of invert at each lam)")

    @field_validator("tilt")
    @classmethod
    def _tilt(cls, v):
        if not 0 < v < math.pi:
            raise ValueError(f"must be in (0, pi) rad; got {v!r}")
        return v

    @field_validator("t_max")
    @classmethod
    def _t_max(cls, v):
        return _positive_or_none(v, " or null (60/eps)")

    @field_validator("dry_deltas")
    @classmethod
    def _deltas(cls, v):
        for i, d in enumerate(v):
            if d is not None and not (math.isfinite(d) and 0 < d < 1):
                raise _KeyError(
                    f"[{i}]", f"must be null (exact) or a slip regularisation in (0, 1); got {d!r}", join=""
                )
            if d in v[:i]:
                raise _KeyError(f"[{i}]", f"delta {d!r} is listed twice", join="")
        return v

    @model_validator(mode="after")
    def _axes(self):
        if self.x.name == self.y.name:
            raise _KeyError(
                "y.name", f"must differ from x.name ({self.x.name!r}); allowed: {', '.join(MAP_AXIS_NAMES)}"
            )
        if self.x.n * self.y.n > MAP_CELLS_LIMIT:
            raise _KeyError("y.n", f"x.n * y.n must be at most {MAP_CELLS_LIMIT}; got {self.x.n * self.y.n}")
        if self.refine is not None:
            for axis in ("x", "y"):
                if getattr(self, axis).n < 2:
                    raise _KeyError(f"{axis}.n", "must be at least 2 to refine the map (refine.levels given)")
            k = 2**self.refine.levels
            fine = ((self.x.n - 1) * k + 1) * ((self.y.n - 1) * k + 1)
            if fine > MAP_CELLS_LIMIT:
                raise _KeyError(
                    "refine.levels",
                    f"the finest grid ((x.n - 1) 2^levels + 1)((y.n - 1) 2^levels + 1) must have at most "
                    f"{MAP_CELLS_LIMIT} cells; got {fine}",
                )
        return self


class ChartAxis(_Section):
    """One axis of a parameter chart: a top parameter from `min` to `max`, classified at `n` evenly spaced values."""

    name: Literal["lam", "alpha", "mu", "rho"]
    min: float
    max: float
    n: int = 41

    @field_validator("n")
    @classmethod
    def _n(cls, v):
        if not 2 <= v <= 400:
            raise ValueError(f"must be an integer in [2, 400]; got {v!r}")
        return v

    @model_validator(mode="after")
    def _range(self):
        for end in ("min", "max"):
            try:
                check_parameter(self.name, getattr(self, end))
            except ParameterError as exc:
                raise _KeyError(end, str(exc)) from None
        if not self.min < self.max:
            raise _KeyError("max", f"must be greater than min = {self.min!r}; got {self.max!r}")
        return self

    def values(self) -> list[float]:
        return [round(self.min + (self.max - self.min) * i / (self.n - 1), 12) for i in range(self.n)]


class ParameterChart(_Section):
    """The parameter chart: a plane of two top parameters, the Jellett constant of the L-dependent loci (or null),
    and lam when lam is not an axis."""

    x: ChartAxis
    y: ChartAxis
    L: float | None = None
    lam: float | None = None

    @field_validator("L")
    @classmethod
    def _L(cls, v):
        return _positive_or_none(v, " or null (no loci at fixed L)")

    @field_validator("lam")
    @classmethod
    def _lam(cls, v):
        return v if v is None else _check_physical("lam", v)

    @model_validator(mode="after")
    def _axes(self):
        if self.x.name == self.y.name:
            raise _KeyError("y.name", f"must differ from x.name ({self.x.name!r}); allowed: lam, alpha, mu, rho")
        if "lam" not in (self.x.name, self.y.name) and self.lam is None:
            raise _KeyError("lam", "required when lam is not an axis of the chart (the tops' C/A)")
        return self


class Study(_Section):
    """One validated study.  See the module docstring for the file format."""

    name: str
    description: str | None = None
    top: Top = Field(default_factory=Top)
    models: list[str] = Field(default_factory=lambda: list(MODEL_NAMES), min_length=1)
    lambdas: list[float] | None = Field(None, min_length=1)
    lambda_range: LambdaRange | None = None
    window: Window = Field(default_factory=Window)
    compute: Compute = Field(default_factory=Compute)
    lambda_continuation: LambdaContinuation | None = None
    validation: Validation | None = None
    numerics: Numerics = Field(default_factory=Numerics)
    output: Output = Field(default_factory=lambda: Output())  # type: ignore[call-arg]  # defaults in Output
    execution: Execution = Field(default_factory=lambda: Execution())
    outcome_map: OutcomeMap | None = None
    parameter_chart: ParameterChart | None = None

    @field_validator("name")
    @classmethod
    def _slug(cls, v):
        if not re.match(SLUG_PATTERN, v):
            raise ValueError(
                "must be a folder-safe name: 1-64 letters, digits, '_', '-', '.', starting and ending "
                f"with a letter or digit; got {_short(v)}"
            )
        return v

    @field_validator("models")
    @classmethod
    def _models(cls, v):
        allowed = ", ".join(MODEL_NAMES)
        for i, m in enumerate(v):
            if m not in MODEL_NAMES:
                raise _KeyError(
                    f"[{i}]", f"unknown model {m!r}{_did_you_mean(m, MODEL_NAMES)}; allowed: {allowed}", join=""
                )
            if m in v[:i]:
                raise _KeyError(f"[{i}]", f"model {m!r} is listed twice", join="")
        return v

    @field_validator("lambdas")
    @classmethod
    def _lambdas(cls, v):
        if v is None:
            return v
        for i, x in enumerate(v):
            try:
                _check_physical("lam", x)
            except ValueError as exc:
                raise _KeyError(f"[{i}]", str(exc), join="") from None
            if x in v[:i]:
                raise _KeyError(f"[{i}]", f"lambda {x!r} is listed twice", join="")
        return v

    @model_validator(mode="after")
    def _resolve(self):
        phys = self.top.physical_top()
        if phys is not None:
            if self.lambdas is not None:
                raise _KeyError(
                    "lambdas",
                    f"is fixed by top.physical (C/A = {phys.lam:.6g}); remove 'lambdas' (lambda_range may still "
                    "be given for a continuation in lambda)",
                )
            object.__setattr__(self, "lambdas", [phys.lam])
            for model in self.models:
                try:
                    phys.eps_for(model)
                except ValueError as exc:
                    key = str(exc).split(" ", 1)[0]
                    raise _KeyError(f"top.physical.{key}", f"{exc} (model {model!r} is listed)") from None
        if self.lambdas is None and self.lambda_range is None and self.outcome_map is None and not self.parameter_chart:
            raise _KeyError(
                "lambdas",
                "required: give 'lambdas' (a list of lambda values) and/or 'lambda_range' (or 'outcome_map', "
                "'parameter_chart')",
            )
        has_L = self.lambda_continuation is not None
        defaults = {
            "phase_portraits": self.lambdas is not None,
            "equilibria": self.lambdas is not None,
            "nutation_boundaries": self.lambdas is not None,
            "comparison": self.lambdas is not None and len(self.models) >= 2,
            "stability_chart": self.lambda_range is not None,
            "lambda_continuation": self.lambda_range is not None and has_L,
            "validation": False,
            "boundary_topology": False,
            "friction_models": False,
            "outcome_map": self.outcome_map is not None,
            "parameter_chart": self.parameter_chart is not None,
        }
        resolved = {
            k: (defaults[k] if getattr(self.compute, k) is None else getattr(self.compute, k)) for k in COMPUTE_ITEMS
        }
        for item in PER_LAMBDA_ITEMS:
            if resolved[item] and self.lambdas is None:
                raise _KeyError(f"compute.{item}", "needs a 'lambdas' list (it is a per-lambda analysis)")
        if resolved["comparison"] and len(self.models) < 2:
            raise _KeyError("compute.comparison", f"needs at least 2 models; got {self.models!r}")
        if resolved["lambda_continuation"]:
            if self.lambda_range is None:
                raise _KeyError("compute.lambda_continuation", "needs 'lambda_range' {min, max}")
            if not has_L:
                raise _KeyError("compute.lambda_continuation", "needs 'lambda_continuation.jellett_L' (a list of L)")
        if resolved["boundary_topology"] and self.lambda_range is None:
            raise _KeyError("compute.boundary_topology", "needs 'lambda_range' {min, max, points or step}")
        if resolved["outcome_map"] and self.outcome_map is None:
            raise _KeyError("compute.outcome_map", "needs 'outcome_map' {x: {name, min, max, n}, y: {...}}")
        if resolved["parameter_chart"] and self.parameter_chart is None:
            raise _KeyError("compute.parameter_chart", "needs 'parameter_chart' {x: {name, min, max}, y: {...}}")
        if self.outcome_map is not None and phys is None:
            for axis in ("x", "y"):
                if getattr(self.outcome_map, axis).name in PHYSICAL_AXIS_NAMES:
                    raise _KeyError(
                        f"outcome_map.{axis}.name",
                        f"{getattr(self.outcome_map, axis).name!r} needs a top in SI units (top.physical); "
                        "use spin / tilt for a dimensionless top",
                    )
        if resolved["stability_chart"] and self.lambda_range is None:
            raise _KeyError("compute.stability_chart", "needs 'lambda_range' {min, max, points or step}")
        if self.validation is not None and not resolved["validation"]:
            raise _KeyError("validation", "is used by compute.validation only, which is off; add it to compute")
        if self.numerics.step_control():
            key = next(k for k in ("ds", "ds_min", "ds_max", "max_points") if getattr(self.numerics, k) is not None)
            own = [item for item in OWN_STEP_CONTROL_ITEMS if resolved[item]]
            if own:
                raise _KeyError(
                    f"numerics.{key}",
                    f"does not reach {', '.join(own)} (its continuation has step control of its own); remove it, "
                    "or compute that item in a study of its own",
                )
            if not any(resolved[item] for item in CURVE_ITEMS):
                raise _KeyError(
                    f"numerics.{key}",
                    f"only continuations use it, and none of the computed items continues a curve (those that do: "
                    f"{', '.join(CURVE_ITEMS)}); remove it",
                )
        object.__setattr__(self, "compute", Compute(**resolved))
        return self

    # ----- conveniences for the runner
    def enabled_outputs(self) -> list[str]:
        return self.compute.enabled()

    def range_lambdas(self) -> list[float]:
        return self.lambda_range.values() if self.lambda_range is not None else []

    def top_parameters(self, lam: float, model: str | None = None):
        """The validated TopParameters at lam (eps of `model` for a physical top; `top.eps` otherwise)."""
        from tippe_bif.model.parameters import TopParameters

        eps = self.top.eps if model is None else self.top.eps_for(model)
        return TopParameters(lam, alpha=self.top.alpha, mu=self.top.mu, rho=self.top.rho, eps=eps)

    def normalised(self) -> dict[str, Any]:
        """The study as it will run, with every default filled in (JSON-ready)."""
        return self.model_dump(mode="json")


# ---------------------------------------------------------------------------------------------
# helpers shared with the loader


class _KeyError(ValueError):
    """A ValueError raised inside a validator that points at a sub-key of the validated value.

    `sub` is appended to the location pydantic reports: ".max" (join=".") or "[3]" (join="").
    """

    def __init__(self, sub: str, message: str, join: str = "."):
        super().__init__(message)
        self.sub = sub
        self.join = join
        self.message = message


def _did_you_mean(word, choices) -> str:
    import difflib

    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    if not close:
        low = {c.lower(): c for c in choices}
        close = difflib.get_close_matches(word.lower(), list(low), n=1, cutoff=0.6)
        close = [low[c] for c in close]
    return f" (did you mean {close[0]!r}?)" if close else ""


def _short(value, limit: int = 60) -> str:
    import reprlib

    r = reprlib.Repr()
    r.maxstring = limit
    r.maxother = limit
    r.maxlevel = 2
    text = r.repr(value)
    return text.replace("\n", " ").replace("\r", " ")


SECTIONS: dict[str, type[BaseModel]] = {
    "top": Top,
    "top.physical": PhysicalTopSpec,
    "lambda_range": LambdaRange,
    "window": Window,
    "compute": Compute,
    "lambda_continuation": LambdaContinuation,
    "validation": Validation,
    "numerics": Numerics,
    "output": Output,
    "execution": Execution,
    "outcome_map": OutcomeMap,
    "outcome_map.x": MapAxis,
    "outcome_map.y": MapAxis,
    "outcome_map.refine": Refine,
    "parameter_chart": ParameterChart,
    "parameter_chart.x": ChartAxis,
    "parameter_chart.y": ChartAxis,
}
