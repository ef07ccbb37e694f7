"""Pure sensor measurement models (no Drake): IMU, GPS, motion capture, optical flow.

Each model turns the plant truth into one packed :mod:`systems.avionics` record
per sample. ``truth`` is the plant's 13-entry rigid-body state
(:data:`systems.rigid_body.STATE`: ``p_world`` m ENU, ``v_body`` m/s FLU, ``q``
body to world, ``omega_body`` rad/s FLU); a model with an ``extra_input``
(the IMU: ``specific_force_body``, the non-gravity force over mass, m/s^2, FLU,
``+g`` on z at rest) reads that too. Every sample carries ``timestamp_s = t_k``
(capture time), ``valid`` and ``sequence``: the initial (pre-sample) record has
``valid = 0``, ``sequence = 0``; each taken sample advances ``sequence`` by one,
so after sample ``k`` it is ``k + 1``. A model is built from a
:class:`~systems.sensor_suite.SensorSuite` (its config, channels, seed, noise
switch and faults) and registered in :data:`systems.sensor_registry.SENSORS`.

* IMU (README era, rdd2.md §7.2): ``omega_m = omega + b_g + n_g``, ``f_m = f + b_a +
  n_a`` in FLU. White noise per sample ``n ~ N(0, Q / dt)`` from the continuous
  spectral densities ``Q_g`` (rad^2/s), ``Q_a`` (m^2/s^3) with ``dt`` the IMU
  period; bias random walks ``b_{k+1} = b_k + w_k``, ``w_k ~ N(0, Q_b dt)`` from
  ``Q_bg`` (rad^2/s^3), ``Q_ba`` (m^2/s^5), starting at the configured initial
  bias. Sample ``k`` carries ``b_k`` (the bias before the step: the reference's
  ``pre(bias)``). ``dt`` should be the estimator's IMU period, so the noise matches
  the ``Q`` the estimator is given.
* GPS: ``p_m = p + n_p``, ``v_m = R(q) v_b + n_v`` (ENU) with the declared
  covariances; ``geodetic`` (lat deg, lon deg, alt m, WGS-84) is that of ``p_m``
  (:class:`~systems.local_geodetic.LocalGeodetic`, which equals
  ``origin.to_geodetic(p_m)`` to 1e-13 deg at a quarter of the cost), so the
  record's geodetic and ENU positions agree through the
  :class:`~geometry.geodesy.GeodeticOrigin` (``origin.to_enu`` of the geodetic is
  ``p_m`` to 1e-8 m; the reference reported the truth's geodetic, as information
  only). ``position_valid = velocity_valid = valid``.
* Motion capture: ``p_m = p + n_p``; ``q_m = q ⊗ Exp(n_att)`` (right, body-frame
  small-angle noise of the declared body covariance, which is what the filters'
  residual ``Log(q_hat^-1 ⊗ q_m)`` sees), normalised, sign ``w >= 0``.
* Optical flow (:mod:`systems.optical_flow`, against the plane ``n . p = d``): raw
  line-of-sight rate (noiseless, informational, as in the reference), compensated
  planar body velocity ``+ n_v`` (declared 2x2 covariance), slant range along the
  boresight ``+ n_rho`` (declared variance), integration time = the period,
  quality 1. ``valid = quality = 0`` and zero measurements when the plane is not
  visible.

Noise (:mod:`systems.noise`): each deviate is a pure function of (seed, channel,
sample index ``k``), scaled by ``L`` with ``L L^T`` the exact declared covariance
(:func:`systems.noise.covariance_factor`; the diagonal's square roots for a
diagonal matrix). The covariances in the records are the declared ones, so the
estimator is told exactly what was applied. ``enable_sensor_noise=False`` makes
every noise term zero and holds the biases at their initial values (the noiseless
diagnostic run); the records still carry the declared covariances. Faults:
:mod:`systems.sensor_faults`.

Performance: the updates are scalar Python on ``tolist()`` values, with the noise
factors and the record's constant tail (covariances) cached; ``bench/sensors.py``
reports microseconds per update (about 15 us for the IMU model, of which 11 us
are its 12 deviates).
"""

from __future__ import annotations

import math

import numpy as np

from . import noise, optical_flow
from .avionics import GPS_SAMPLE, IMU_SAMPLE, MOCAP_SAMPLE, OPTICAL_FLOW_SAMPLE
from .layouts import VectorLayout
from .local_geodetic import LocalGeodetic
from .rigid_body import SPECIFIC_FORCE
from .sensor_faults import FaultState, FaultWindows


def _rows(L) -> tuple:
    return tuple(tuple(r) for r in np.asarray(L, dtype=float).tolist())


def _mv(L, z, i: int = 0) -> list:
    """``L @ z[i:i + n]`` for an n x n (n = 2 or 3) tuple of rows ``L``, unrolled on plain floats."""
    if len(L) == 2:
        (a, b), (c, d) = L
        x, y = z[i], z[i + 1]
        return [a * x + b * y, c * x + d * y]
    (a, b, c), (d, e, f), (g, h, m) = L
    x, y, w = z[i], z[i + 1], z[i + 2]
    return [a * x + b * y + c * w, d * x + e * y + f * w, g * x + h * y + m * w]


def unit_rotation(q) -> tuple:
    """``(q normalised, R(q) rows)`` for a quaternion [w, x, y, z] given as floats."""
    w, x, y, z = q
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w * s, x * s, y * s, z * s
    return (w, x, y, z), (
        (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)),
        (2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)),
        (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)),
    )


class SensorModel:
    """The noise, faults and record assembly shared by the sensors; subclasses give :meth:`measure`.

    ``step(t, sequence, internal, truth, extra)`` takes sample ``k = internal[0]``
    at capture time ``t`` and returns ``(sample or None when frozen, internal)``:
    the new record (a list in the layout's order) and the new internal state
    ``[k + 1, ...]`` (the IMU appends its biases).
    """

    layout: VectorLayout
    """The packed record (its name is the sensor system's output port)."""
    sensor: str
    """The registered sensor name (:data:`systems.sensor_registry.SENSORS`)."""
    measurement_names: tuple
    """The measurement components, in the order a ``bias_step`` fault's ``value`` lists them."""
    extra_input: VectorLayout | None = None
    """A second input besides the truth (the IMU's specific force), or None."""
    internal_names: tuple = ("sample_index",)

    def __init__(self, suite, channel_groups: tuple):
        if not all(hasattr(suite, a) for a in ("config_of", "faults_of", "channels", "seed", "enable_sensor_noise")):
            raise ValueError(f"suite must be a SensorSuite, got {suite!r}")
        self.suite = suite
        self.config = suite.config_of(self.sensor)
        self.period_s = self.config.period_s
        self.faults = FaultWindows(suite.faults_of(self.sensor))
        self.noise = self.noise_source(channel_groups)

    def noise_source(self, channel_groups: tuple) -> noise.NormalSource:
        """The deviates of the suite's channels of ``channel_groups`` (:class:`~systems.sensor_registry.ChannelMap` fields)."""
        channels = sum((getattr(self.suite.channels, g) for g in channel_groups), ())
        return noise.NormalSource(self.suite.seed, channels, self.suite.enable_sensor_noise)

    def initial_sample(self) -> np.ndarray:
        """The record before the first sample: ``valid = 0``, ``sequence = 0``, zero measurements."""
        return np.zeros(self.layout.size)

    def initial_internal(self) -> np.ndarray:
        """``[sample_index = 0, ...]``."""
        return np.zeros(1)

    def step(self, t: float, sequence: float, internal, truth, extra=None):
        k = int(internal[0])
        fault = self.faults.at(t)
        body, valid, rest = self.measure(k, truth, extra, internal[1:], fault)
        new_internal = [k + 1.0, *rest]
        if fault.freeze:
            return None, new_internal
        return [t, 1.0 if valid and not fault.dropout else 0.0, sequence + 1.0, *body], new_internal

    def measure(self, k: int, truth, extra, rest, fault: FaultState):
        """``(record entries after the header, valid, new internal state after the index)``."""
        raise NotImplementedError

    def sample(self, k: int, truth, extra=None, internal=None) -> np.ndarray:
        """Sample ``k`` at capture time ``k period_s`` from ``truth`` alone (no Drake): the packed record.

        ``internal`` (the state after the index, e.g. the IMU biases) defaults to
        the initial one. The record's ``sequence`` is ``k + 1``.
        """
        rest = self.initial_internal()[1:].tolist() if internal is None else list(internal)
        t = k * self.period_s
        rec, _ = self.step(t, float(k), [float(k), *rest], [float(c) for c in truth],
                           None if extra is None else [float(c) for c in extra])
        return np.array(rec)


class ImuModel(SensorModel):
    """IMU: ``omega + b_g + n_g``, ``f + b_a + n_a`` (FLU); bias random walks (module docstring).

    ``extra`` is the specific force (3, m/s^2, FLU). Internal state: ``[k, b_g (3),
    b_a (3)]``.
    """

    layout = IMU_SAMPLE
    sensor = "imu"
    measurement_names = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")
    extra_input = SPECIFIC_FORCE
    internal_names = ("sample_index", "gyro_bias_x", "gyro_bias_y", "gyro_bias_z",
                      "accel_bias_x", "accel_bias_y", "accel_bias_z")

    def __init__(self, suite):
        super().__init__(suite, ("imu_gyro", "imu_accel"))
        c = self.config
        self.walk_noise = self.noise_source(("gyro_bias_walk", "accel_bias_walk"))
        dt = c.period_s
        f = noise.covariance_factor
        self.gyro_covariance = noise.white_noise_covariance(c.gyro_noise_density_rad2_s, dt)
        self.accel_covariance = noise.white_noise_covariance(c.accel_noise_density_m2_s3, dt)
        self.gyro_walk_covariance = noise.random_walk_covariance(c.gyro_bias_density_rad2_s3, dt)
        self.accel_walk_covariance = noise.random_walk_covariance(c.accel_bias_density_m2_s5, dt)
        self._lg, self._la = _rows(f(self.gyro_covariance)), _rows(f(self.accel_covariance))
        self._wg, self._wa = _rows(f(self.gyro_walk_covariance)), _rows(f(self.accel_walk_covariance))

    def initial_internal(self) -> np.ndarray:
        c = self.config
        return np.array([0.0, *c.initial_gyro_bias_rad_s, *c.initial_accel_bias_m_s2])

    def measure(self, k, truth, extra, bias, fault):
        n = self.noise.draw(k)
        wx, wy, wz = truth[10:13]
        fx, fy, fz = extra
        bgx, bgy, bgz, bax, bay, baz = bias
        (gx, gy, gz), (ax, ay, az) = _mv(self._lg, n, 0), _mv(self._la, n, 3)
        out = [wx + bgx + gx, wy + bgy + gy, wz + bgz + gz, fx + bax + ax, fy + bay + ay, fz + baz + az]
        if self.walk_noise.enabled:
            w = self.walk_noise.draw(k)
            (dgx, dgy, dgz), (dax, day, daz) = _mv(self._wg, w, 0), _mv(self._wa, w, 3)
            bias = [bgx + dgx, bgy + dgy, bgz + dgz, bax + dax, bay + day, baz + daz]
        if fault.offset is not None:
            out = [a + b for a, b in zip(out, fault.offset)]
        if fault.nan:
            out = [math.nan] * 6
        return out, True, bias



class GpsModel(SensorModel):
    """GPS: ENU position and velocity with the declared covariances, geodetic through the origin."""

    layout = GPS_SAMPLE
    sensor = "gps"
    measurement_names = ("position_x", "position_y", "position_z", "velocity_x", "velocity_y", "velocity_z")

    def __init__(self, suite):
        super().__init__(suite, ("gps_position", "gps_velocity"))
        c = self.config
        self.origin = c.origin
        self.geodetic = LocalGeodetic(c.origin)
        self.position_covariance = np.array(c.position_covariance_m2)
        self.velocity_covariance = np.array(c.velocity_covariance_m2_s2)
        self._lp = _rows(noise.covariance_factor(self.position_covariance))
        self._lv = _rows(noise.covariance_factor(self.velocity_covariance))
        self._tail = [*self.position_covariance.ravel().tolist(), *self.velocity_covariance.ravel().tolist()]

    def initial_sample(self) -> np.ndarray:
        s = np.zeros(self.layout.size)
        s[-18:] = self._tail
        o = self.origin
        s[self.layout.slice("geodetic")] = (o.lat_deg, o.lon_deg, o.alt_m)
        return s

    def measure(self, k, truth, extra, rest, fault):
        n = self.noise.draw(k)
        _, (r0, r1, r2) = unit_rotation(truth[6:10])
        u, v, w = truth[3:6]
        dp, dv = _mv(self._lp, n, 0), _mv(self._lv, n, 3)
        pos = [a + b for a, b in zip(truth[0:3], dp)]
        vel = [r0[0] * u + r0[1] * v + r0[2] * w + dv[0], r1[0] * u + r1[1] * v + r1[2] * w + dv[1],
               r2[0] * u + r2[1] * v + r2[2] * w + dv[2]]
        if fault.offset is not None:
            off = fault.offset
            pos = [a + b for a, b in zip(pos, off[0:3])]
            vel = [a + b for a, b in zip(vel, off[3:6])]
        if fault.nan:
            pos, vel, geo = [math.nan] * 3, [math.nan] * 3, (math.nan, math.nan, math.nan)
        else:
            geo = self.geodetic(*pos)
        flag = 0.0 if fault.dropout else 1.0
        return [flag, flag, *geo, *pos, *vel, *self._tail], True, rest


class MocapModel(SensorModel):
    """Motion capture: ENU position and the body-to-world quaternion with right body-frame attitude noise."""

    layout = MOCAP_SAMPLE
    sensor = "mocap"
    measurement_names = ("position_x", "position_y", "position_z", "attitude_x", "attitude_y", "attitude_z")

    def __init__(self, suite):
        super().__init__(suite, ("mocap_position", "mocap_attitude"))
        c = self.config
        self.position_covariance = np.array(c.position_covariance_m2)
        self.attitude_covariance = np.array(c.attitude_covariance_rad2)
        self._lp = _rows(noise.covariance_factor(self.position_covariance))
        self._la = _rows(noise.covariance_factor(self.attitude_covariance))
        self._tail = [*self.position_covariance.ravel().tolist(), *self.attitude_covariance.ravel().tolist()]

    def initial_sample(self) -> np.ndarray:
        s = np.zeros(self.layout.size)
        s[self.layout.slice("attitude")] = (1.0, 0.0, 0.0, 0.0)
        s[-18:] = self._tail
        return s

    def measure(self, k, truth, extra, rest, fault):
        n = self.noise.draw(k)
        dp, da = _mv(self._lp, n, 0), _mv(self._la, n, 3)
        pos = [a + b for a, b in zip(truth[0:3], dp)]
        if fault.offset is not None:
            pos = [a + b for a, b in zip(pos, fault.offset[0:3])]
            da = [a + b for a, b in zip(da, fault.offset[3:6])]
        (w, x, y, z), _ = unit_rotation(truth[6:10])
        # q ⊗ Exp(da)
        ex, ey, ez = da
        t2 = ex * ex + ey * ey + ez * ez
        if t2 < 1e-8:
            c, s = 1.0 - t2 / 8.0, 0.5 - t2 / 48.0
        else:
            t = math.sqrt(t2)
            c, s = math.cos(0.5 * t), math.sin(0.5 * t) / t
        bx, by, bz = s * ex, s * ey, s * ez
        qw = w * c - x * bx - y * by - z * bz
        qx = w * bx + x * c + y * bz - z * by
        qy = w * by - x * bz + y * c + z * bx
        qz = w * bz + x * by - y * bx + z * c
        m = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if qw < 0.0:
            m = -m
        att = [qw * m, qx * m, qy * m, qz * m]
        if fault.nan:
            pos, att = [math.nan] * 3, [math.nan] * 4
        return [*pos, *att, *self._tail], True, rest


class OpticalFlowModel(SensorModel):
    """Optical flow against the configured plane (:mod:`systems.optical_flow`), noise on velocity and range."""

    layout = OPTICAL_FLOW_SAMPLE
    sensor = "optical_flow"
    measurement_names = ("velocity_forward", "velocity_left", "ground_distance")

    def __init__(self, suite):
        super().__init__(suite, ("flow_velocity", "flow_ground_distance"))
        c = self.config
        self.plane, self.grid = c.plane, c.grid
        self.velocity_covariance = np.array(c.velocity_covariance_m2_s2)
        self.ground_distance_variance = c.ground_distance_variance_m2
        self._lv = _rows(noise.covariance_factor(self.velocity_covariance))
        self._sr = math.sqrt(c.ground_distance_variance_m2)
        self._cov = self.velocity_covariance.ravel().tolist()
        self._tail = [c.ground_distance_variance_m2, c.period_s]

    def initial_sample(self) -> np.ndarray:
        s = np.zeros(self.layout.size)
        s[self.layout.slice("velocity_covariance_body")] = self._cov
        s[-3:-1] = self._tail
        return s

    def measure(self, k, truth, extra, rest, fault):
        n = self.noise.draw(k)
        _, R = unit_rotation(truth[6:10])
        fm = optical_flow.optical_flow(truth[0:3], truth[3:6], R, truth[10:13], self.plane, self.grid)
        if fm.visible:
            dv = _mv(self._lv, n, 0)
            vel = [fm.velocity_body[0] + dv[0], fm.velocity_body[1] + dv[1]]
            rng = fm.ground_distance_m + self._sr * n[2]
            if fault.offset is not None:
                off = fault.offset
                vel = [vel[0] + off[0], vel[1] + off[1]]
                rng += off[2]
            flow, quality = list(fm.flow_rate), 1.0
        else:
            flow, vel, rng, quality = [0.0, 0.0], [0.0, 0.0], 0.0, 0.0
        if fault.nan:
            flow, vel, rng = [math.nan] * 2, [math.nan] * 2, math.nan
        return [*flow, *vel, *self._cov, rng, *self._tail, quality], fm.visible, rest

