"""The sections of a study file (pydantic models, strict, unknown keys refused): the top, the lambda values, the
window, the numerics, the output, the execution and the inputs of the compute items that have some (validation,
lambda_continuation, outcome_map, parameter_chart).

The study itself (`tippe_bif.study.spec.StudySpec`, `tippe_bif.study.schema.Study`) is assembled from these; the
file format is described in `tippe_bif.study.schema` and docs/study-format.md.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from tippe_bif.model.parameters import DEFAULT_WINDOW, TOP_DEFAULTS, ParameterError, check_parameter, describe_range
from tippe_bif.study.keys import _KeyError, physical_error_key

SLUG_PATTERN = r"^[A-Za-z0-9](?:[A-Za-z0-9_.-]{0,62}[A-Za-z0-9])?$"
AMPLITUDES = ("paper", "theta", "energy", "action")
FORMATS = ("png", "pdf")
PAGE_FORMAT = "html"  # not a figure format: the explorer page results/<name>/index.html (tippe_bif.explorer)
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


class Top(_Section):
    """The top: dimensionless parameters (lam is given per analysis by lambdas/lambda_range), or `physical`.

    With `physical` (SI units) the dimensionless keys are derived from it and must not be given; lam is then
    C/A of that top, eps depends on the law (`eps_for`).
    """

    alpha: float = TOP_DEFAULTS["alpha"]
    mu: float = TOP_DEFAULTS["mu"]
    rho: float = TOP_DEFAULTS["rho"]
    eps: float = TOP_DEFAULTS["eps"]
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
            raise _KeyError(physical_error_key(exc, "physical"), str(exc)) from None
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
    # Step control of every continuation the study runs (None: the adaptive defaults of tippe_bif.analysis.tracing).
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
        """The continuation step control the study sets (keys of tippe_bif.analysis.tracing.STEP_CONTROL_KEYS)."""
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
