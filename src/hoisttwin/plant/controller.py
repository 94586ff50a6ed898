"""The drive: speed loop (thesis eq. 13) and balance torque (Table 1, docs/model.md §3 and §6).

Pure functions of the signals they need, shared by both backends.
"""

from __future__ import annotations

from dataclasses import dataclass

from hoisttwin.params import HoistParams

__all__ = ["SpeedLoop", "thesis_balance_torque_error_N_m"]


@dataclass(frozen=True)
class SpeedLoop:
    """First-order speed controller and balance torque.

    ``dM/dt = (Km·(ω_ref − ω) − M)/τ`` with ``ω_ref = v_ref/r``; the torque acting on the
    rotor (and, reversed, on the stator) is ``M + M_bal`` with
    ``M_bal = r·g·(m2 − m3) + balance_torque_error``, m2 and m3 the *current* side masses.

    Attributes
    ----------
    gain_N_m_s : float
        Km in N·m·s.
    time_constant_s : float
        τ in s.
    sheave_radius_m : float
        r in m.
    gravity_m_s2 : float
        g in m/s².
    balance_torque_error_N_m : float
        Constant error added to the controller's M_bal in N·m (a load-weighing error).
    """

    gain_N_m_s: float
    time_constant_s: float
    sheave_radius_m: float
    gravity_m_s2: float
    balance_torque_error_N_m: float = 0.0

    @classmethod
    def from_params(cls, params: HoistParams, balance_torque_error_N_m: float = 0.0) -> SpeedLoop:
        """Build from machine parameters."""
        return cls(params.drive.speed_gain_N_m_s, params.drive.time_constant_s,
                   params.machine.sheave_radius_m, params.environment.gravity_m_s2,
                   float(balance_torque_error_N_m))

    def torque_rate(self, speed_ref_m_s: float, rotor_speed_rad_s: float,
                    torque_N_m: float) -> float:
        """dM/dt in N·m/s for car-speed reference ``speed_ref_m_s`` (m/s)."""
        command = self.speed_command(speed_ref_m_s, rotor_speed_rad_s)
        return (command - torque_N_m) / self.time_constant_s

    def speed_command(self, speed_ref_m_s: float, rotor_speed_rad_s: float) -> float:
        """The filter input Km·(ω_ref − ω) in N·m (what the motor torque relaxes towards)."""
        return self.gain_N_m_s * (speed_ref_m_s / self.sheave_radius_m - rotor_speed_rad_s)

    def balance_torque(self, m2_kg: float, m3_kg: float) -> float:
        """M_bal in N·m from the current side masses (kg), including the configured error."""
        return (self.sheave_radius_m * self.gravity_m_s2 * (m2_kg - m3_kg)
                + self.balance_torque_error_N_m)


def thesis_balance_torque_error_N_m(params: HoistParams) -> float:
    """The balance-torque error that reproduces the thesis' results, N·m.

    −r·g·ρ·A·L_tot: the weight torque of the rope-mass imbalance with the car at the top
    landing, = −r·g·(m_rcw − m_rc) (−1194.73 N·m for the thesis machine; derivation in
    docs/model.md §6). The thesis' controller included the rope masses in M_bal while its
    plant's gravity did not balance them; this constant reproduces its Fig. 8 drift.

    Parameters
    ----------
    params : HoistParams
        Machine parameters.

    Returns
    -------
    float
        The error to pass as ``balance_torque_error_N_m``, N·m.
    """
    return -(params.machine.sheave_radius_m * params.environment.gravity_m_s2
             * params.rope.mass_per_length_kg_m * params.rope.travel_m)
