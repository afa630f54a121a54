"""Motor operating envelopes at a bus voltage: peak and continuous regions (paper Fig. 2).

Orchestrates :mod:`sizing.components.motor`, :mod:`~sizing.components.pwm` and
:mod:`~sizing.components.drive`: the peak envelope (drive peak current, voltage
line, mechanical speed limit), the continuous envelope (thermal limit with the PWM
ripple at its worst duty, the drive's continuous current, the voltage line with
the hot winding), with and without a series inductor. SI units inside; the plot
shows rpm and mN·m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sizing.components import motor as motor_model
from sizing.components import pwm
from sizing.components.drive import check_bus_voltage, check_drive


@dataclass(frozen=True)
class EnvelopeResult:
    """Envelopes of one motor + drive (+ inductor) at one or more bus voltages.

    Arrays over speed have the speed grid as their last axis; a leading axis (if
    any) follows ``V_bus``.

    Attributes
    ----------
    motor_key, drive_name : str
    V_bus : bus voltage [V].
    speed : speed grid, 0 .. omega_max [rad/s].
    peak_torque : peak shaft torque [N·m] (with the inductor's resistance, if any).
    peak_limit : which limit binds the peak torque: ``"current"``, ``"voltage"``,
        ``"speed"`` (above the reachable speed).
    max_speed : highest reachable speed [rad/s].
    continuous_torque : continuous shaft torque with the inductor (if any) [N·m].
    continuous_torque_without_inductor : same without the inductor [N·m].
    continuous_current : continuous current with the inductor [A].
    continuous_current_without_inductor : [A].
    continuous_limit : which limit binds the continuous current: ``"thermal"``,
        ``"drive"``, ``"voltage"``, ``"speed"`` (above omega_max) or ``"losses"``
        (no current left after the no-load losses and the ripple).
    ripple_pp, ripple_rms : worst-duty PWM ripple with the inductor [A].
    ripple_pp_without_inductor, ripple_rms_without_inductor : [A].
    L_terminal : terminal inductance of the path with the inductor [H].
    inductor_name : name of the inductor or ``""``.
    inductor_mass : mass of all inductors fitted [kg] (three, one per lead, when two
        are in the path).
    T_amb : ambient temperature [°C].
    """

    motor_key: str
    drive_name: str
    V_bus: np.ndarray
    speed: np.ndarray
    peak_torque: np.ndarray
    peak_limit: np.ndarray
    max_speed: np.ndarray
    continuous_torque: np.ndarray
    continuous_torque_without_inductor: np.ndarray
    continuous_current: np.ndarray
    continuous_current_without_inductor: np.ndarray
    continuous_limit: np.ndarray
    ripple_pp: np.ndarray
    ripple_rms: np.ndarray
    ripple_pp_without_inductor: np.ndarray
    ripple_rms_without_inductor: np.ndarray
    L_terminal: np.ndarray
    inductor_name: str
    inductor_mass: float
    T_amb: float


def peak_limit_label(motor, speed, V_bus, drive, R_extra=0.0):
    """Which limit binds the peak torque at each speed: current, voltage or speed."""
    v_current = motor_model.voltage_limited_current(motor, speed, V_bus, drive.m_max,
                                                    R_extra=R_extra)
    reachable = speed <= motor_model.max_speed(motor, V_bus, drive.m_max, R_extra=R_extra)
    return np.where(~reachable, "speed",
                    np.where(v_current < np.asarray(drive.I_peak), "voltage", "current"))


def continuous_limit_label(motor, speed, V_bus, drive, T_amb, i_ripple_rms, R_extra=0.0):
    """Which limit binds the continuous current at each speed."""
    thermal = motor_model.continuous_current(motor, speed, T_amb, i_ripple_rms)
    voltage = motor_model.voltage_limited_current(motor, speed, V_bus, drive.m_max,
                                                  motor.T_w_max, R_extra)
    label = np.where(thermal <= np.minimum(voltage, drive.I_cont), "thermal",
                     np.where(voltage <= drive.I_cont, "voltage", "drive"))
    label = np.where(thermal <= 0, "losses", label)
    return np.where(speed > np.asarray(motor.omega_max), "speed", label)


def _continuous(motor, speed, V_bus, drive, T_amb, i_ripple_rms, R_extra):
    current = np.minimum(motor_model.continuous_current(
        motor, speed, T_amb, i_ripple_rms, R_extra, V_bus, drive.m_max), drive.I_cont)
    torque = np.asarray(motor.k_t) * current - motor_model.loss_torque(motor, speed)
    return current, np.where(current > 0, np.maximum(torque, 0.0), 0.0)


def operating_envelope(motor, V_bus, drive, inductor=None, T_amb=25.0, n_points=200,
                       inductor_count_in_path=pwm.INDUCTORS_IN_PATH):
    """Peak and continuous operating envelopes of a motor on a drive at a bus voltage.

    Peak: :func:`~sizing.components.motor.peak_torque` with the drive's peak current
    and modulation, winding at 25 °C. Continuous: thermal limit
    (:func:`~sizing.components.motor.continuous_current`) with the ripple RMS at the
    worst duty (:func:`~sizing.components.pwm.ripple_pp_worst`, conservative),
    capped by the drive's continuous current and the voltage line of the hot winding.
    With an inductor, ``inductor_count_in_path`` of them add their L and R_dc.

    Parameters
    ----------
    motor : MotorParams
    V_bus : numeric
        Bus voltage(s) [V]; an array adds a leading axis to the results.
    drive : DriveParams
    inductor : InductorParams or None
        Series inductor per motor lead.
    T_amb : float
        Ambient temperature [°C].
    n_points : int
        Points of the speed grid 0 .. omega_max.
    inductor_count_in_path : int
        See :mod:`sizing.components.pwm`.

    Returns
    -------
    EnvelopeResult
    """
    check_drive(drive)
    V_bus = check_bus_voltage(drive, V_bus)
    V = V_bus[..., None]
    speed = np.linspace(0.0, float(np.max(motor.omega_max)), int(n_points))
    R_extra = pwm.series_resistance(inductor, inductor_count_in_path)
    R_path = np.asarray(motor.R_25) + R_extra
    L_path = pwm.terminal_inductance(motor.L, inductor, inductor_count_in_path)
    pp_without = pwm.ripple_pp_worst(V_bus, motor.R_25, motor.L, drive.f_pwm, drive.modulation)
    pp_with = pwm.ripple_pp_worst(V_bus, R_path, L_path, drive.f_pwm, drive.modulation)
    rms_without, rms_with = pwm.ripple_rms(pp_without), pwm.ripple_rms(pp_with)
    I_with, tau_with = _continuous(motor, speed, V, drive, T_amb, rms_with[..., None], R_extra)
    I_without, tau_without = _continuous(motor, speed, V, drive, T_amb, rms_without[..., None], 0.0)
    n_inductors = 0 if inductor is None else pwm.inductors_installed(inductor_count_in_path)
    return EnvelopeResult(
        motor_key=motor.key, drive_name=drive.name, V_bus=V_bus, speed=speed,
        peak_torque=motor_model.peak_torque(motor, speed, V, drive.I_peak, drive.m_max,
                                            R_extra=R_extra),
        peak_limit=peak_limit_label(motor, speed, V, drive, R_extra),
        max_speed=motor_model.max_speed(motor, V_bus, drive.m_max, R_extra=R_extra),
        continuous_torque=tau_with, continuous_torque_without_inductor=tau_without,
        continuous_current=I_with, continuous_current_without_inductor=I_without,
        continuous_limit=continuous_limit_label(motor, speed, V, drive, T_amb,
                                                rms_with[..., None], R_extra),
        ripple_pp=pp_with, ripple_rms=rms_with,
        ripple_pp_without_inductor=pp_without, ripple_rms_without_inductor=rms_without,
        L_terminal=L_path,
        inductor_name="" if inductor is None else str(inductor.name),
        inductor_mass=float(n_inductors * (0.0 if inductor is None else np.sum(inductor.mass))),
        T_amb=float(T_amb),
    )


def _rows(result):
    """Split a result with an array of voltages into (V, peak, continuous, continuous
    without inductor, max_speed) rows."""
    return zip(np.atleast_1d(result.V_bus), np.atleast_2d(result.peak_torque),
               np.atleast_2d(result.continuous_torque),
               np.atleast_2d(result.continuous_torque_without_inductor),
               np.atleast_1d(result.max_speed))


def _up_to_first_zero(values):
    """Mask: True up to and including the first zero of a falling envelope."""
    positive = values > 0
    return positive | np.concatenate([[True], positive[:-1]])


def plot_envelopes(results, path, torque_unit="mN·m"):
    """Draw peak and continuous regions per bus voltage (paper Fig. 2 style) to a file.

    Torque vs speed [rpm]: for each voltage a lightly filled peak region bounded by
    its envelope line and a darker continuous region; continuous regions are
    drawn with the inductor when the result has one, and the continuous limit
    without it as a dotted line.

    Parameters
    ----------
    results : EnvelopeResult or sequence of them
    path : str or path-like
        Output image file (format from the extension).
    torque_unit : ``"mN·m"`` or ``"N·m"``

    Returns
    -------
    str
        The path written.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sizing.units import rad_s_to_rpm

    if isinstance(results, EnvelopeResult):
        results = [results]
    scale = {"mN·m": 1e3, "N·m": 1.0}[torque_unit]
    fig, ax = plt.subplots(figsize=(7.0, 4.5), dpi=150)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    k = 0
    title = []
    for result in results:
        title.append(result.motor_key)
        rpm = rad_s_to_rpm(result.speed)
        for V, peak, cont, cont_without, w_max in _rows(result):
            c = colours[k % len(colours)]
            k += 1
            peak_line = np.where(result.speed <= w_max, peak * scale, np.nan)
            cont_line = np.where(_up_to_first_zero(cont), cont * scale, np.nan)
            ax.fill_between(rpm, 0, peak * scale, color=c, alpha=0.15, lw=0)
            ax.plot(rpm, peak_line, color=c, lw=1.5, label=f"{V:g} V peak")
            ax.fill_between(rpm, 0, cont * scale, color=c, alpha=0.45, lw=0)
            ax.plot(rpm, cont_line, color=c, lw=1.2, ls="--", label=f"{V:g} V continuous"
                    + (" (with inductor)" if result.inductor_name else ""))
            if result.inductor_name:
                ax.plot(rpm, np.where(_up_to_first_zero(cont_without), cont_without * scale,
                                      np.nan), color=c, lw=1.0, ls=":",
                        label=f"{V:g} V continuous without inductor")
    ax.axvline(rad_s_to_rpm(float(np.max(results[0].speed))), color="0.3", lw=0.8, ls=":",
               label="max permissible speed")
    ax.set_xlabel("motor speed [rpm]")
    ax.set_ylabel(f"motor torque [{torque_unit}]")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.set_title(f"Operating range: {', '.join(dict.fromkeys(title))} "
                 f"(ambient {results[0].T_amb:g} °C)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return str(path)
