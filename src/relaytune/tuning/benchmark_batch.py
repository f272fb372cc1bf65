"""The Åström–Hägglund benchmark batch as relaytune plant specs.

Åström & Hägglund chose a batch of processes "representative of the dynamics typically
encountered in process control" to derive and test the AMIGO rules (K. J. Åström and
T. Hägglund, "Revisiting the Ziegler–Nichols step response method for PID control",
J. Process Control 14 (2004) 635-650, and *Advanced PID Control*, ISA 2006, §7.2). Its
families, with the members kept here (a spread over each family's parameter, extremes
included):

====================  ==========================================  ===========================
family                transfer function                           members
====================  ==========================================  ===========================
P1 FOPDT              ``e^{-s}/(1 + sT)``                         T = 0.1, 1, 10, 50
P2 double lag         ``e^{-s}/(1 + sT)^2``                       T = 0.1, 1, 10, 20
P3 lag + double lag   ``1/((1 + s)(1 + sT)^2)``                   T = 0.1, 2, 10
P4 equal lags         ``1/(1 + s)^n``                             n = 3, 4, 8
P5 fast + slow modes  ``1/((1+s)(1+as)(1+a^2 s)(1+a^3 s))``       a = 0.2, 0.5
P6 integrating        ``e^{-s L}/(s (1 + s T))``, ``T + L = 1``   L = 0.1, 0.5
P8 RHP zero           ``(1 - a s)/(1 + s)^3``                     a = 0.1, 0.5, 1, 2
P9 oscillatory        ``1/((1 + s)(1 + 1.4 s T + (s T)^2))``      T = 0.5, 2, 5
====================  ==========================================  ===========================

Added beside the published batch, for the loops it leaves out: a pure integrator with
dead time ``e^{-s}/s``, a lightly damped oscillatory plant ``e^{-0.5 s}/(s^2 + 0.6 s + 1)``
(damping 0.3, where P9 has 0.7), and two reverse-acting processes, ``-e^{-0.5 s}/(1 + s)``
(cooling) and ``-e^{-s}/s`` (a level drained by the manipulated outflow).
"""

from __future__ import annotations

__all__ = ["BENCHMARK_BATCH", "REVERSE_ACTING"]

#: name -> plant spec (every one parses with :func:`relaytune.plants.parse_plant_spec`)
BENCHMARK_BATCH: dict[str, str] = {
    "P1 T=0.1": "fopdt:K=1,T1=0.1,D=1",
    "P1 T=1": "fopdt:K=1,T1=1,D=1",
    "P1 T=10": "fopdt:K=1,T1=10,D=1",
    "P1 T=50": "fopdt:K=1,T1=50,D=1",
    "P2 T=0.1": "sopdt:K=1,T1=0.1,D=1",
    "P2 T=1": "sopdt:K=1,T1=1,D=1",
    "P2 T=10": "sopdt:K=1,T1=10,D=1",
    "P2 T=20": "sopdt:K=1,T1=20,D=1",
    "P3 T=0.1": "lags:K=1,T=1+0.1x2",
    "P3 T=2": "lags:K=1,T=1+2x2",
    "P3 T=10": "lags:K=1,T=1+10x2",
    "P4 n=3": "lags:K=1,T=1x3",
    "P4 n=4": "lags:K=1,T=1x4",
    "P4 n=8": "lags:K=1,T=1x8",
    "P5 a=0.2": "lags:K=1,T=1+0.2+0.04+0.008",
    "P5 a=0.5": "lags:K=1,T=1+0.5+0.25+0.125",
    "P6 L=0.1": "ifopdt:K=1,T1=0.9,D=0.1",
    "P6 L=0.5": "ifopdt:K=1,T1=0.5,D=0.5",
    "IPDT": "ipdt:K=1,D=1",
    "P8 a=0.1": "tf:num=-0.1;1,den=1;3;3;1",
    "P8 a=0.5": "tf:num=-0.5;1,den=1;3;3;1",
    "P8 a=1": "tf:num=-1;1,den=1;3;3;1",
    "P8 a=2": "tf:num=-2;1,den=1;3;3;1",
    "P9 T=0.5": "tf:num=1,den=0.25;0.95;1.7;1",
    "P9 T=2": "tf:num=1,den=4;6.8;3.8;1",
    "P9 T=5": "tf:num=1,den=25;32;8;1",
    "osc zeta=0.3": "tf:num=1,den=1;0.6;1,D=0.5",
    "reverse FOPDT": "fopdt:K=-1,T1=1,D=0.5",
    "reverse IPDT": "ipdt:K=-1,D=1",
}

#: the members whose gain is negative (a relay test must be reversed for them)
REVERSE_ACTING: tuple[str, ...] = ("reverse FOPDT", "reverse IPDT")
