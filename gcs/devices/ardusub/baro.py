"""The virtual ArduSub's barometers: which instance is the water (depth) sensor, what the
SCALED_PRESSURE messages carry, and the autopilot's own depth estimate.

Firmware behaviour followed (ArduPilot, read and written down here in our own words;
docs/mavlink.md lists each behaviour and its function):

- ``Sub::init_ardupilot`` (ArduSub/system.cpp): ``baro.calibrate(false)`` at boot (the ground
  pressure is the pressure then, so the depth reads 0 at boot), and the *first* instance of
  water type becomes the primary (``set_primary_baro``); with none, instance 0 and no depth sensor.
- ``AP_Baro::update`` for a water-type sensor: altitude = (ground_pressure - P)/9800/BARO_SPEC_GRAV,
  positive up (depth = -altitude), no temperature or density compensation.
- ``Sub::read_barometer`` (ArduSub/sensors.cpp), in the 10 Hz ``update_altitude`` task: after the
  update, a positive primary altitude (the sensor reads less than the reference: above the surface)
  calls ``AP_Baro::update_calibration``, which takes the present pressure as the new reference;
  the reference so ratchets to the lowest pressure seen (armed or not; 4.1.1 "Always calibrate
  barometer if negative depth is detected"). The altitude already computed stays until the next
  update, so the depth reads negative for one 100 ms tick, then 0.
- ``GCS_MAVLINK::send_scaled_pressure_instance``: SCALED_PRESSURE, SCALED_PRESSURE2 and
  SCALED_PRESSURE3 carry instances 0, 1, 2, sent whenever the instance exists, with no health
  check; press_abs = pressure/100 (hPa, float), temperature = celsius*100 converted to int16
  (truncated). (Sub <= 4.1 overrides SCALED_PRESSURE3 with its TSYS01 water-temperature sensor and
  master falls back to instance 2 without one; this model is the latter: no TSYS01.)

The drivers accumulate samples and publish their average when ``AP_Baro::update`` runs; here
every :meth:`Barometers.update` call is a sample and the 10 Hz tick publishes the average of those
since the last tick, so the messages and the depth change at 10 Hz.

Stand-ins: the air (enclosure) barometers read ``enclosure_pressure_pa`` (default 101325 Pa) plus
a slow seeded random-walk drift, at the enclosure temperature; the air instances' own altitude,
BARO_FLTR_RNG, BARO_ALT_OFFSET, BARO_FIELD_ELV, the preflight calibration command and sensor
health are not modelled.
"""

from __future__ import annotations

import math

import numpy as np

ATMOSPHERE_PA = 101_325.0
UPDATE_HZ = 10.0  # Sub's update_altitude task
#: the MAVLink message carrying each instance
MESSAGES = ("SCALED_PRESSURE", "SCALED_PRESSURE2", "SCALED_PRESSURE3")
MAX_INSTANCES = 3


class Barometers:
    """The autopilot's barometer instances; one (``water_instance``) is the water sensor (a Bar30).

    ``count`` is the number of instances (default: 2, or ``water_instance + 1`` if more):
    a Pixhawk with a Bar30 on its external I2C bus is instance 0 air (internal) and 1 water,
    the default; ArduPilot's SITL puts the water sensor on instance 0."""

    def __init__(self, water_instance: int = 1, count: int | None = None, *, spec_grav: float = 1.0,
                 drift_pa_per_sqrt_s: float = 1.0, seed: int = 0):
        if water_instance not in range(MAX_INSTANCES):
            raise ValueError(f"water_instance = {water_instance} is outside the allowed range [0, 2]")
        count = max(2, water_instance + 1) if count is None else int(count)
        if not water_instance < count <= MAX_INSTANCES:
            raise ValueError(f"count = {count} must be in [{water_instance + 1}, {MAX_INSTANCES}] "
                             f"for water_instance = {water_instance}")
        if spec_grav <= 0:
            raise ValueError(f"spec_grav = {spec_grav} must be > 0 (BARO_SPEC_GRAV)")
        self.water_instance = water_instance
        self.count = count
        self.kinds = tuple("water" if i == water_instance else "air" for i in range(count))
        #: the first water-type instance (Sub::init_ardupilot's choice)
        self.primary = self.kinds.index("water")
        self.spec_grav = spec_grav
        self.drift_pa_per_sqrt_s = drift_pa_per_sqrt_s
        self._rng = np.random.default_rng(seed)
        self._drift = np.zeros(count)
        self._sum_p = np.zeros(count)
        self._sum_t = np.zeros(count)
        self._n = 0
        self.pressure_pa = np.full(count, math.nan)  # published (at the 10 Hz tick)
        self.temperature_c = np.full(count, math.nan)
        self.ground_pressure_pa = math.nan  # of the primary
        self.altitude_m = 0.0  # of the primary, positive up
        self.calibrations = 0  # update_calibration calls (ratchets), for tests and summaries
        self._t_sample: float | None = None
        self._next_tick: float | None = None

    @property
    def water_message(self) -> str:
        """The MAVLink message that carries the depth sensor."""
        return MESSAGES[self.water_instance]

    def update(self, t: float, true_pressure_pa: float, water_temp_c: float, *,
               enclosure_pressure_pa: float = ATMOSPHERE_PA, enclosure_temp_c: float = 25.0) -> bool:
        """One sample at time ``t`` (s): the water sensor reads ``true_pressure_pa`` (absolute, Pa) at
        ``water_temp_c``; the air ones the enclosure. Returns True when the 10 Hz task ran."""
        if self._t_sample is not None and self.drift_pa_per_sqrt_s > 0 and t > self._t_sample:
            self._drift += self._rng.normal(0.0, self.drift_pa_per_sqrt_s * math.sqrt(t - self._t_sample), self.count)
        self._t_sample = t
        for i, kind in enumerate(self.kinds):
            if kind == "water":
                self._sum_p[i] += true_pressure_pa
                self._sum_t[i] += water_temp_c
            else:
                self._sum_p[i] += enclosure_pressure_pa + self._drift[i]
                self._sum_t[i] += enclosure_temp_c
        self._n += 1
        if self._next_tick is None:  # boot: publish and calibrate at once (calibrate(false))
            self._publish()
            self.ground_pressure_pa = float(self.pressure_pa[self.primary])
            self.altitude_m = 0.0
            self._next_tick = t + 1.0 / UPDATE_HZ
            return True
        if t + 1e-9 < self._next_tick:
            return False
        while self._next_tick <= t + 1e-9:
            self._next_tick += 1.0 / UPDATE_HZ
        self._publish()
        self._read_barometer()
        return True

    def _publish(self) -> None:
        self.pressure_pa = self._sum_p / self._n
        self.temperature_c = self._sum_t / self._n
        self._sum_p = np.zeros(self.count)
        self._sum_t = np.zeros(self.count)
        self._n = 0

    def _read_barometer(self) -> None:
        p = float(self.pressure_pa[self.primary])
        self.altitude_m = (self.ground_pressure_pa - p) / 9800.0 / self.spec_grav
        if self.altitude_m > 0.0:  # above the reference: re-zero (update_calibration)
            # the new reference applies from the next update: this tick's altitude stays positive
            self.ground_pressure_pa = p
            self.calibrations += 1

    def message_fields(self, instance: int) -> tuple[float, int]:
        """(press_abs hPa, temperature cdegC) of SCALED_PRESSURE (0), SCALED_PRESSURE2 (1),
        SCALED_PRESSURE3 (2). ValueError for an instance that does not exist (not sent)."""
        if instance not in range(self.count):
            raise ValueError(f"barometer instance {instance} does not exist ({self.count} instances): "
                             f"{MESSAGES[instance] if 0 <= instance < MAX_INSTANCES else 'no message'} is not sent")
        if math.isnan(self.pressure_pa[instance]):
            raise ValueError("no barometer sample yet: call update() first")
        return float(self.pressure_pa[instance]) / 100.0, int(self.temperature_c[instance] * 100.0)

    def autopilot_depth_m(self) -> float:
        """The autopilot's depth estimate (m, positive down): -altitude of the primary. It gives
        GLOBAL_POSITION_INT.relative_alt = -1000 depth (mm) and VFR_HUD.alt = -depth (m)."""
        return -self.altitude_m
