"""The virtual ArduSub's parameter table: names and firmware defaults for two generations.

``default_params(generation, frame_config, sysid)`` is the table in the order the vehicle serves
it (the parameter index is the insertion order). Two generations (docs/mavlink.md, section 10):

* ``"4.1"`` (Gen B): ``SYSID_THISMAV`` / ``SYSID_MYGCS``, no ``FS_GCS_TIMEOUT`` (the GCS timeout is
  the fixed 2.5 s), 16 joystick buttons, ``SRn_*`` stream rates.
* ``"4.7"`` (Gen D, master): ``MAV_SYSID`` / ``MAV_GCS_SYSID`` / ``MAV_GCS_SYSID_HI`` / ``MAV_OPTIONS``,
  ``FS_GCS_TIMEOUT`` 5 s, 32 buttons (16..31 without defaults), ``MAVn_*`` stream rates,
  ``RC7_OPTION`` 214 and ``RC8_OPTION`` 213 (mount yaw / pitch), ``SURFACE_MAX_THR``.

Defaults read in the firmware's source are exact (the FS_*, JS_*, PILOT_*, SURFACE_DEPTH,
button table, RC3_TRIM, stream rates, FRAME_CONFIG, ANGLE_MAX, RC_SPEED...). The rest of the
families (ATC_*, PSC_*, INS_*, COMPASS_*, EK3_*, BATT_*, SERVOn_*, LOG_*, ...) carry plausible
firmware values so a ground station sees a table of the real size and shape; they are not read
by the simulation.
"""

from __future__ import annotations

GENERATIONS = ("4.1", "4.7")

#: BTNn_FUNCTION / BTNn_SFUNCTION defaults (Sub::default_js_buttons), buttons 0..15
DEFAULT_BUTTONS: tuple[tuple[int, int], ...] = (
    (0, 0), (5, 0), (7, 0), (6, 0), (4, 0), (1, 0), (3, 0), (21, 0),
    (48, 0), (23, 27), (22, 26), (42, 47), (43, 46), (33, 45), (32, 44), (0, 0),
)

#: the names of this vehicle's system id and the ground station's, per generation
SYSID_PARAM = {"4.1": "SYSID_THISMAV", "4.7": "MAV_SYSID"}
GCS_SYSID_PARAM = {"4.1": "SYSID_MYGCS", "4.7": "MAV_GCS_SYSID"}

#: ArduSub's stream-rate defaults (Hz) for the first link
STREAM_DEFAULTS = {"RAW_SENS": 2, "EXT_STAT": 2, "RC_CHAN": 2, "RAW_CTRL": 0, "POSITION": 3,
                   "EXTRA1": 10, "EXTRA2": 10, "EXTRA3": 3, "PARAMS": 0, "ADSB": 0}


def _family(out: dict, prefix: str, values: dict) -> None:
    for k, v in values.items():
        out[f"{prefix}{k}"] = float(v)


def default_params(generation: str = "4.1", frame_config: int = 1, sysid: int = 1) -> dict[str, float]:
    """The firmware's parameter table of ``generation`` ("4.1" or "4.7"), insertion-ordered."""
    if generation not in GENERATIONS:
        raise ValueError(f"firmware = {generation!r} is not one of {', '.join(GENERATIONS)}")
    new = generation == "4.7"
    p: dict[str, float] = {}
    p["FORMAT_VERSION"] = 1.0
    if new:
        _family(p, "MAV_", {"SYSID": sysid, "GCS_SYSID": 255, "GCS_SYSID_HI": 0, "OPTIONS": 0,
                            "TELEM_DELAY": 0})
    else:
        _family(p, "SYSID_", {"THISMAV": sysid, "MYGCS": 255})
        p["TELEM_DELAY"] = 0.0
    p["GCS_PID_MASK"] = 0.0
    p["SURFACE_DEPTH"] = -10.0
    # failsafes (ArduSub/Parameters.cpp)
    p["FS_GCS_ENABLE"] = 2.0
    if new:
        p["FS_GCS_TIMEOUT"] = 5.0
    _family(p, "FS_", {"LEAK_ENABLE": 1, "PRESS_ENABLE": 0, "PRESS_MAX": 105000, "TEMP_ENABLE": 0,
                       "TEMP_MAX": 62, "PILOT_INPUT": 2, "PILOT_TIMEOUT": 3.0, "EKF_ACTION": 0,
                       "EKF_THRESH": 0.8, "CRASH_CHECK": 0, "TERRAIN_ENAB": 0})
    p["XTRACK_ANG_LIM"] = 45.0
    # pilot and joystick
    # PILOT_VELZ_MAX is 500 cm/s in config.h, but the vehicle's defaults table sets 100 (4.1.1:
    # "Change default PILOT_VELZ_MAX to 1 m/s"); SPEED_DN 0 means "as SPEED_UP"
    pilot = {"SPEED_UP": 100, "SPEED_DN": 0, "ACCEL_Z": 100, "THR_FILT": 0}
    if new:
        pilot["SPEED"] = 200  # PILOT_SPEED_DEFAULT: value not read in the firmware (plausible)
    _family(p, "PILOT_", pilot)
    p["THR_DZ"] = 100.0
    _family(p, "JS_", {"GAIN_DEFAULT": 0.5, "GAIN_MAX": 1.0, "GAIN_MIN": 0.25, "GAIN_STEPS": 4,
                       "LIGHTS_STEPS": 8, "THR_GAIN": 1.0})
    if new:
        p["SURFACE_MAX_THR"] = 0.1
    p["FRAME_CONFIG"] = float(frame_config)
    p["ANGLE_MAX"] = 4500.0
    p["RC_SPEED"] = 200.0
    p["WP_YAW_BEHAVIOR"] = 1.0
    p["LOG_BITMASK"] = 830.0
    p["DISARM_DELAY"] = 0.0
    _family(p, "RCMAP_", {"ROLL": 2, "PITCH": 1, "THROTTLE": 3, "YAW": 4, "FORWARD": 5, "LATERAL": 6})
    # joystick buttons (AP_JSButton): defaults 0 except the Sub table
    for i in range(32 if new else 16):
        fn, sfn = DEFAULT_BUTTONS[i] if i < 16 else (0, 0)
        p[f"BTN{i}_FUNCTION"] = float(fn)
        p[f"BTN{i}_SFUNCTION"] = float(sfn)
    # motors (AP_Motors6DOF / AP_MotorsMulticopter)
    _family(p, "MOT_", {"YAW_HEADROOM": 200, "THST_EXPO": 0, "SPIN_MAX": 0.95, "BAT_VOLT_MAX": 0,
                        "BAT_VOLT_MIN": 0, "BAT_CURR_MAX": 0, "PWM_TYPE": 0, "PWM_MIN": 1100, "PWM_MAX": 1900,
                        "SPIN_MIN": 0.15, "SPIN_ARM": 0.1, "BAT_CURR_TC": 5, "THST_HOVER": 0.5,
                        "HOVER_LEARN": 0, "SAFE_DISARM": 0, "YAW_SV_ANGLE": 30, "SPOOL_TIME": 0.5,
                        "BOOST_SCALE": 0, "BAT_IDX": 0, "SLEW_UP_TIME": 0, "SLEW_DN_TIME": 0,
                        "SAFE_TIME": 1, "FV_CPLNG_K": 1.0})
    for i in range(1, 9):
        p[f"MOT_{i}_DIRECTION"] = 1.0
    # RC input channels (RC_Channel): RC3's trim is the throttle's 1100 up to 4.1 (init_rc_in
    # forced it); newer firmware's defaults table sets 1500 and the modes take (norm_input + 1) / 2
    # (the same 0-1 throttle for 1100-1900 either way)
    for i in range(1, 17):
        option = 214 if (new and i == 7) else 213 if (new and i == 8) else 0
        _family(p, f"RC{i}_", {"MIN": 1100, "TRIM": 1100 if (i == 3 and not new) else 1500, "MAX": 1900,
                                "REVERSED": 0,
                                "DZ": 30 if i <= 6 else 0, "OPTION": option})
    _family(p, "RC_", {"OVERRIDE_TIME": 3.0, "OPTIONS": 32, "PROTOCOLS": 1})
    # servo outputs (SRV_Channel): motors 1..8 on outputs 1..8
    for i in range(1, 17):
        fn = 32 + i if i <= 8 else 0
        _family(p, f"SERVO{i}_", {"MIN": 1100, "MAX": 1900, "TRIM": 1500, "REVERSED": 0, "FUNCTION": fn})
    _family(p, "SERVO_", {"AUTO_TRIM": 0, "RATE": 50, "DSHOT_RATE": 0, "DSHOT_ESC": 0, "GPIO_MASK": 0,
                          "RC_FS_MSK": 0})
    # MAVLink stream rates, four links
    for link in range(4):
        prefix = f"MAV{link + 1}_" if new else f"SR{link}_"
        for name, hz in STREAM_DEFAULTS.items():
            p[f"{prefix}{name}"] = float(hz if link == 0 else 0)
    # serial ports
    serial = [(115, 2), (57, 2), (57, 5), (38, 5), (38, -1), (57, -1), (57, -1), (115, -1)]
    for i, (baud, proto) in enumerate(serial):
        _family(p, f"SERIAL{i}_", {"BAUD": baud, "PROTOCOL": proto, "OPTIONS": 0})
    p["SERIAL_PASS1"] = 0.0
    p["SERIAL_PASS2"] = -1.0
    p["SERIAL_PASSTIMO"] = 15.0
    # barometers (AP_Baro): three probes, the Bar30 external
    _family(p, "BARO", {"1_GND_PRESS": 0, "_GND_TEMP": 0, "_ALT_OFFSET": 0, "_PRIMARY": 0, "_EXT_BUS": -1,
                        "_SPEC_GRAV": 1.0, "2_GND_PRESS": 0, "3_GND_PRESS": 0, "_FLTR_RNG": 0, "_PROBE_EXT": 0,
                        "1_DEVID": 0, "2_DEVID": 0, "3_DEVID": 0, "_OPTIONS": 0, "1_WCF_ENABLE": 0})
    # attitude controller (AC_AttitudeControl_Sub)
    _family(p, "ATC_", {"SLEW_YAW": 6000, "ACCEL_Y_MAX": 110000, "RATE_FF_ENAB": 0, "ACCEL_R_MAX": 180000,
                        "ACCEL_P_MAX": 180000, "ANGLE_BOOST": 0, "ANG_RLL_P": 6, "ANG_PIT_P": 6, "ANG_YAW_P": 6,
                        "ANG_LIM_TC": 1.0, "RATE_R_MAX": 0, "RATE_P_MAX": 0, "RATE_Y_MAX": 0,
                        "INPUT_TC": 1.0, "THR_MIX_MIN": 0.1, "THR_MIX_MAX": 0.5, "THR_MIX_MAN": 0.5})
    for axis, (kp, ki, kd, filt) in {"RLL": (0.135, 0.09, 0.0036, 30), "PIT": (0.135, 0.09, 0.0036, 30),
                                     "YAW": (0.18, 0.018, 0.0, 2.5)}.items():
        _family(p, f"ATC_RAT_{axis}_", {"P": kp, "I": ki, "D": kd, "IMAX": 0.5 if axis != "YAW" else 0.222,
                                        "FF": 0, "FLTT": 0 if axis != "YAW" else filt, "FLTE": 0 if axis != "YAW"
                                        else 2.5, "FLTD": filt if axis != "YAW" else 0, "SMAX": 0})
    # position controller (AC_PosControl_Sub)
    _family(p, "PSC_", {"POSZ_P": 3.0, "VELZ_P": 8.0, "VELZ_I": 0, "VELZ_IMAX": 1000, "VELZ_D": 0,
                        "VELZ_FF": 0, "VELZ_FLTE": 5, "ACCZ_P": 0.5, "ACCZ_I": 0.1, "ACCZ_D": 0,
                        "ACCZ_IMAX": 100, "ACCZ_FF": 0, "ACCZ_FLTT": 0, "ACCZ_FLTE": 20, "ACCZ_FLTD": 0,
                        "ACCZ_SMAX": 0, "POSXY_P": 1, "VELXY_P": 1, "VELXY_I": 0.5, "VELXY_D": 0,
                        "VELXY_IMAX": 1000, "VELXY_FF": 0, "VELXY_FLTE": 5, "VELXY_FLTD": 5,
                        "ANGLE_MAX": 0, "JERK_XY": 5, "JERK_Z": 5})
    # inertial sensors (AP_InertialSensor)
    ins = {"PRODUCT_ID": 0, "GYRO_FILTER": 20, "ACCEL_FILTER": 20, "USE": 1, "USE2": 1, "USE3": 1,
           "STILL_THRESH": 2.5, "GYR_CAL": 1, "TRIM_OPTION": 1, "ACC_BODYFIX": 2, "FAST_SAMPLE": 1,
           "ENABLE_MASK": 127, "GYRO_RATE": 0, "TCAL_OPTIONS": 0, "RAW_LOG_OPT": 0}
    for i, suffix in enumerate(("", "2", "3")):
        ins[f"GYR{suffix}OFFS_X" if suffix else "GYROFFS_X"] = 0
        ins[f"GYR{suffix}OFFS_Y" if suffix else "GYROFFS_Y"] = 0
        ins[f"GYR{suffix}OFFS_Z" if suffix else "GYROFFS_Z"] = 0
        for ax in "XYZ":
            ins[f"ACC{suffix}OFFS_{ax}" if suffix else f"ACCOFFS_{ax}"] = 0
            ins[f"ACC{suffix}SCAL_{ax}" if suffix else f"ACCSCAL_{ax}"] = 1.0
            ins[f"POS{i + 1}_{ax}"] = 0
        ins[f"ACC{i + 1}_CALTEMP" if i else "ACC1_CALTEMP"] = -300
        ins[f"GYR{i + 1}_CALTEMP"] = -300
        ins[f"ACC_ID{suffix}" if suffix else "ACC_ID"] = 0
        ins[f"GYR_ID{suffix}" if suffix else "GYR_ID"] = 0
    _family(p, "INS_", ins)
    _family(p, "INS_HNTCH_", {"ENABLE": 0, "MODE": 1, "FREQ": 80, "BW": 40, "ATT": 40, "REF": 0,
                              "OPTS": 0, "HMNCS": 3, "FM_RAT": 1.0})
    # compasses (Compass)
    comp = {"OFS_X": 0, "OFS_Y": 0, "OFS_Z": 0, "DEC": 0, "LEARN": 0, "USE": 1, "AUTODEC": 1, "MOTCT": 0,
            "MOT_X": 0, "MOT_Y": 0, "MOT_Z": 0, "ORIENT": 0, "EXTERNAL": 0}
    for n in ("2", "3"):
        comp.update({f"OFS{n}_X": 0, f"OFS{n}_Y": 0, f"OFS{n}_Z": 0, f"MOT{n}_X": 0, f"MOT{n}_Y": 0,
                     f"MOT{n}_Z": 0, f"USE{n}": 1, f"ORIENT{n}": 0, f"EXTERN{n}": 0})
    for n in ("", "2", "3"):
        comp.update({f"DIA{n}_X": 1.0, f"DIA{n}_Y": 1.0, f"DIA{n}_Z": 1.0,
                     f"ODI{n}_X": 0, f"ODI{n}_Y": 0, f"ODI{n}_Z": 0, f"SCALE{n}": 0})
    comp.update({"DEV_ID": 0, "DEV_ID2": 0, "DEV_ID3": 0, "CAL_FIT": 16, "OFFS_MAX": 1800, "TYPEMASK": 0,
                 "FLTR_RNG": 0, "AUTO_ROT": 2, "PRIO1_ID": 0, "PRIO2_ID": 0, "PRIO3_ID": 0, "ENABLE": 1,
                 "OPTIONS": 0, "PMOT_EN": 0})
    _family(p, "COMPASS_", comp)
    # AHRS and EKF3
    _family(p, "AHRS_", {"GPS_GAIN": 1.0, "GPS_USE": 1, "YAW_P": 0.2, "RP_P": 0.2, "WIND_MAX": 0,
                         "TRIM_X": 0, "TRIM_Y": 0, "TRIM_Z": 0, "ORIENTATION": 0, "COMP_BETA": 0.1,
                         "GPS_MINSATS": 6, "EKF_TYPE": 3, "CUSTOM_ROLL": 0, "CUSTOM_PIT": 0, "CUSTOM_YAW": 0})
    _family(p, "EK2_", {"ENABLE": 0})
    _family(p, "EK3_", {"ENABLE": 1, "VELNE_M_NSE": 0.3, "VELD_M_NSE": 0.5, "VEL_I_GATE": 500,
                        "POSNE_M_NSE": 0.5, "POS_I_GATE": 500, "GLITCH_RAD": 25, "ALT_M_NSE": 0.1,
                        "HGT_I_GATE": 500, "HGT_DELAY": 60, "MAG_M_NSE": 0.05, "MAG_CAL": 3,
                        "MAG_I_GATE": 300, "EAS_M_NSE": 1.4, "EAS_I_GATE": 400, "RNG_M_NSE": 0.5,
                        "RNG_I_GATE": 500, "MAX_FLOW": 2.5, "FLOW_M_NSE": 0.25, "FLOW_I_GATE": 300,
                        "FLOW_DELAY": 10, "GYRO_P_NSE": 0.015, "ACC_P_NSE": 0.35, "GBIAS_P_NSE": 0.001,
                        "ABIAS_P_NSE": 0.003, "WIND_P_NSE": 0.2, "WIND_PSCALE": 1.0, "GPS_CHECK": 31,
                        "IMU_MASK": 3, "CHECK_SCALE": 100, "NOAID_M_NSE": 10, "BETA_MASK": 0,
                        "YAW_M_NSE": 0.5, "YAW_I_GATE": 300, "TAU_OUTPUT": 25, "MAGE_P_NSE": 0.001,
                        "MAGB_P_NSE": 0.0001, "RNG_USE_HGT": -1, "TERR_GRAD": 0.1, "BCN_M_NSE": 1,
                        "BCN_I_GTE": 500, "BCN_DELAY": 50, "RNG_USE_SPD": 2, "ACC_BIAS_LIM": 1,
                        "MAG_MASK": 0, "OGN_HGT_MASK": 0, "VIS_VERR_MIN": 0.1, "VIS_VERR_MAX": 0.9,
                        "WENC_VERR": 0.1, "FLOW_USE": 1, "HRT_FILT": 2, "MAG_EF_LIM": 50,
                        "GSF_RUN_MASK": 3, "GSF_USE_MASK": 3, "GSF_RST_MAX": 2, "ERR_THRESH": 0.2,
                        "AFFINITY": 0, "DRAG_BCOEF_X": 0, "DRAG_BCOEF_Y": 0, "DRAG_M_NSE": 0.5,
                        "DRAG_MCOEF": 0, "OGNM_TEST_SF": 2, "OPTIONS": 0, "PRIMARY": 0, "SRC_OPTIONS": 1})
    for n, (posxy, velxy, posz, velz, yaw) in enumerate([(3, 3, 1, 3, 1), (0, 0, 0, 0, 0), (0, 0, 0, 0, 0)]):
        _family(p, f"EK3_SRC{n + 1}_", {"POSXY": posxy, "VELXY": velxy, "POSZ": posz, "VELZ": velz,
                                         "YAW": yaw})
    # batteries (AP_BattMonitor): the BlueROV2's power sense module on the first
    for prefix, monitor in (("BATT_", 4), ("BATT2_", 0)):
        _family(p, prefix, {"MONITOR": monitor, "VOLT_PIN": 2 if monitor else -1, "CURR_PIN": 3 if monitor else -1,
                            "VOLT_MULT": 11.0, "AMP_PERVLT": 37.8788, "AMP_OFFSET": 0.33, "CAPACITY": 18000,
                            "SERIAL_NUM": -1, "LOW_TIMER": 10, "LOW_TYPE": 0, "LOW_VOLT": 0, "LOW_MAH": 0,
                            "CRT_VOLT": 0, "CRT_MAH": 0, "FS_LOW_ACT": 0, "FS_CRT_ACT": 0, "ARM_VOLT": 0,
                            "ARM_MAH": 0, "OPTIONS": 0, "FS_VOLTSRC": 0, "BUS": 0, "SUM_MASK": 0})
    # arming, board, scheduler, notify, stats, logging
    _family(p, "ARMING_", {"REQUIRE": 1, "ACCTHRESH": 0.75, "CHECK": 1, "MIS_ITEMS": 0, "OPTIONS": 0,
                           "MAGTHRESH": 100})
    _family(p, "BRD_", {"SER1_RTSCTS": 2, "SER2_RTSCTS": 2, "SAFETYENABLE": 1, "SBUS_OUT": 0,
                        "SERIAL_NUM": 0, "SAFETY_MASK": 0, "IMU_TARGTEMP": -1, "TYPE": 0, "IO_ENABLE": 1,
                        "SAFETYOPTION": 3, "VBUS_MIN": 4.3, "VSERVO_MIN": 0, "SD_SLOWDOWN": 0,
                        "RTC_TYPES": 1, "RTC_TZ_MIN": 0, "BOOT_DELAY": 0, "OPTIONS": 1, "ALT_CONFIG": 0})
    if not new:
        p["BRD_PWM_COUNT"] = 8.0
    _family(p, "SCHED_", {"DEBUG": 0, "LOOP_RATE": 400, "OPTIONS": 0})
    _family(p, "NTF_", {"LED_BRIGHT": 3, "BUZZ_TYPES": 5, "LED_OVERRIDE": 0, "DISPLAY_TYPE": 0,
                        "OREO_THEME": 0, "BUZZ_PIN": 0, "LED_TYPES": 199, "BUZZ_ON_LVL": 1, "BUZZ_VOLUME": 100,
                        "LED_LEN": 1})
    _family(p, "STAT_", {"BOOTCNT": 0, "FLTTIME": 0, "RUNTIME": 0, "RESET": 0})
    _family(p, "LOG_", {"BACKEND_TYPE": 1, "FILE_BUFSIZE": 16, "DISARMED": 0, "REPLAY": 0,
                        "FILE_DSRMROT": 0, "MAV_BUFSIZE": 8, "FILE_TIMEOUT": 5, "MAX_FILES": 500,
                        "FILE_MB_FREE": 500, "FILE_RATEMAX": 0, "MAV_RATEMAX": 0, "BLK_RATEMAX": 0})
    # GPS, navigation, rangefinder, leak detectors, mount, relays
    _family(p, "GPS_", {"TYPE": 1, "TYPE2": 0, "NAVFILTER": 8, "AUTO_SWITCH": 1, "MIN_DGPS": 100,
                        "SBAS_MODE": 2, "MIN_ELEV": -100, "INJECT_TO": 127, "SBP_LOGMASK": -256,
                        "RAW_DATA": 0, "GNSS_MODE": 0, "SAVE_CFG": 2, "GNSS_MODE2": 0, "AUTO_CONFIG": 1,
                        "RATE_MS": 200, "RATE_MS2": 200, "POS1_X": 0, "POS1_Y": 0, "POS1_Z": 0,
                        "POS2_X": 0, "POS2_Y": 0, "POS2_Z": 0, "DELAY_MS": 0, "DELAY_MS2": 0,
                        "BLEND_MASK": 5, "BLEND_TC": 10, "DRV_OPTIONS": 0})
    _family(p, "WPNAV_", {"SPEED": 500, "RADIUS": 200, "SPEED_UP": 250, "SPEED_DN": 150, "ACCEL": 100,
                          "ACCEL_Z": 100, "RFND_USE": 1, "JERK": 1})
    _family(p, "CIRCLE_", {"RADIUS": 1000, "RATE": 20, "OPTIONS": 1})
    _family(p, "LOIT_", {"ANG_MAX": 0, "SPEED": 1250, "ACC_MAX": 500, "BRK_ACCEL": 250, "BRK_JERK": 500,
                         "BRK_DELAY": 1})
    _family(p, "RNGFND1_", {"TYPE": 0, "PIN": -1, "SCALING": 3, "OFFSET": 0, "FUNCTION": 0, "MIN_CM": 20,
                            "MAX_CM": 700, "STOP_PIN": -1, "RMETRIC": 1, "PWRRNG": 0, "GNDCLEAR": 10,
                            "ADDR": 0, "POS_X": 0, "POS_Y": 0, "POS_Z": 0, "ORIENT": 25})
    for n, pin in ((1, 27), (2, -1), (3, -1)):
        _family(p, f"LEAK{n}_", {"PIN": pin, "LOGIC": 1})
    _family(p, "MNT_", {"TYPE": 1, "DEFLT_MODE": 3, "RC_RATE": 0, "ANGMIN_TIL": -4500, "ANGMAX_TIL": 4500,
                        "ANGMIN_PAN": -4500, "ANGMAX_PAN": 4500, "ANGMIN_ROL": -4500, "ANGMAX_ROL": 4500,
                        "NEUTRAL_X": 0, "NEUTRAL_Y": 0, "NEUTRAL_Z": 0, "RETRACT_X": 0, "RETRACT_Y": 0,
                        "RETRACT_Z": 0, "STAB_TILT": 0, "STAB_PAN": 0, "STAB_ROLL": 0, "JSTICK_SPD": 100,
                        "LEAD_RLL": 0, "LEAD_PTCH": 0})
    _family(p, "RELAY_", {"PIN": 13, "PIN2": -1, "PIN3": -1, "PIN4": -1, "PIN5": -1, "PIN6": -1,
                          "DEFAULT": 0})
    _family(p, "TERRAIN_", {"ENABLE": 0, "SPACING": 100, "OPTIONS": 0})
    _family(p, "TEMP_", {"TYPE": 0, "BUS": 0, "ADDR": 0})
    _family(p, "CAN_", {"P1_DRIVER": 0, "P2_DRIVER": 0, "D1_PROTOCOL": 1, "D2_PROTOCOL": 1, "LOGLEVEL": 0})
    return p
