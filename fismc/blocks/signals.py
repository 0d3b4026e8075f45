"""The signals of Fig. 2, declared once (conventions §7).

Every block, the closed loop and the FMU interfaces take their labels, units
and descriptions from `SIGNALS`, so that a name means one thing everywhere.
"""

from dataclasses import dataclass

__all__ = ["Signal", "SIGNALS", "labels"]


@dataclass(frozen=True)
class Signal:
    """A vector signal: its base name, SI unit, description and length rule."""

    name: str
    unit: str
    description: str
    size: str = "m"  # "m" joint vector, or a fixed length as a string

    def length(self, m):
        return m if self.size == "m" else int(self.size)


_TABLE = [
    Signal("theta_d", "rad", "desired joint angles (inverse kinematics of p_d)"),
    Signal("dtheta_d", "rad/s", "desired joint velocities"),
    Signal("ddtheta_d", "rad/s2", "desired joint accelerations"),
    Signal("p_d", "m", "desired end-effector position", "3"),
    Signal("theta", "rad", "joint angles"),
    Signal("dtheta", "rad/s", "joint velocities"),
    Signal("theta_m", "rad", "measured joint angles (sensor block, with noise)"),
    Signal("dtheta_m", "rad/s", "measured joint velocities (sensor block, with noise)"),
    Signal("tau", "N.m", "joint torques tau = M0 U_omega"),
    Signal("tau_cmd", "N.m", "commanded joint torques, before a torque limit"),
    Signal("Fu", "rad/s2", "F_omega + U_omega, the model part of eq. (6) for the observer"),
    Signal("d_hat", "rad/s2", "estimate of the lumped disturbance (z1 of eq. 8)"),
    Signal("z0", "rad/s", "observer estimate of omega_e (z0 of eq. 8)"),
    Signal("z2", "rad/s3", "observer estimate of the disturbance rate (z2 of eq. 8)"),
    Signal("d_tau", "rad/s2", "external disturbance d_tau = -M0^-1 tau_d"),
    Signal("d", "rad/s2", "lumped disturbance the plant feels, d = ddtheta - M0^-1 (tau - H0)"),
    Signal("u_f", "m/s", "current velocity in the base frame", "3"),
    Signal("a_f", "m/s2", "current acceleration in the base frame", "3"),
    Signal("p", "m", "end-effector position", "3"),
    Signal("s", "rad/s", "sliding variable (eq. 4 or eq. 18)"),
    Signal("w", "rad/s", "auxiliary state w of eq. (10)"),
    Signal("integral", "rad/s", "integral term of the fractional sliding surface (eq. 4)"),
    Signal("theta_e_integral", "rad.s", "integral of the angle error, int theta_e dt (eq. 18)"),
]

#: name -> Signal, in the order of Fig. 2.
SIGNALS = {sig.name: sig for sig in _TABLE}


def labels(name, m):
    """python-control labels ``name[0] ... name[n-1]`` of signal ``name``.

    Parameters
    ----------
    name : str
        A signal of `SIGNALS`.
    m : int
        Number of joints (for joint vectors).

    Returns
    -------
    list of str

    Examples
    --------
    >>> labels('tau', 3), labels('p', 6)
    (['tau[0]', 'tau[1]', 'tau[2]'], ['p[0]', 'p[1]', 'p[2]'])
    """
    return [f"{name}[{i}]" for i in range(SIGNALS[name].length(m))]
