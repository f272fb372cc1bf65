"""Process models with exact dead time.

=========================  ======================================================
:class:`FOPDT`             ``K e^{-Ds}/(T1 s+1)``
:class:`SOPDT`             ``K e^{-Ds}/((T1 s+1)(T2 s+1))``, or a double pole
:class:`HigherOrderPDT`    ``K(-T0 s+1)e^{-Ds}/(T1 s+1)^n`` (reference eq. 3.7)
:class:`UnderdampedSOPDT`  ``K e^{-Ds}/(T^2 s^2 + 2 zeta T s + 1)`` (complex poles)
:class:`ZeroSOPDT`         ``K(-T0 s+1)e^{-Ds}/((T1 s+1)(T2 s+1))`` (a zero)
:class:`IPDT`              ``K e^{-Ds}/s``
:class:`IFOPDT`            ``K e^{-Ds}/(s(T1 s+1))``
:class:`UnstableFOPDT`     ``K e^{-Ds}/(T1 s-1)``
:class:`LagCascade`        ``K e^{-Ds}/prod(T_i s+1)``
:class:`ReferenceCircuit`  the reference hardware's eight buffered RC stages
:class:`TransferFunctionPlant`  any rational transfer function with dead time
:func:`parse_plant_spec`   build a plant from ``'fopdt:K=1,T1=10,D=1'``
:func:`plant_from_control` from a python-control ``TransferFunction`` (FOPDT/SOPDT/... recognised)
:func:`as_plant`           a Plant, a spec string or a python-control system -> Plant
:func:`simulate_response`  exact open-loop response to a piecewise-constant input
:func:`step_response`      step response on a default horizon
:class:`PlantStepper`      advance a plant exactly one sample at a time (emulated rigs)
=========================  ======================================================
"""

from relaytune.plants.base import Plant, StateSpaceRealization
from relaytune.plants.convert import as_plant, plant_from_control
from relaytune.plants.fopdt import FOPDT, UnstableFOPDT
from relaytune.plants.integrating import IFOPDT, IPDT
from relaytune.plants.lags import LagCascade, ReferenceCircuit
from relaytune.plants.rational import TransferFunctionPlant
from relaytune.plants.response import StepResponse, simulate_response, step_response
from relaytune.plants.sopdt import SOPDT, HigherOrderPDT, UnderdampedSOPDT, ZeroSOPDT
from relaytune.plants.spec import SPEC_KINDS, parse_plant_spec
from relaytune.plants.stepper import PlantStepper

__all__ = [
    "FOPDT",
    "IFOPDT",
    "IPDT",
    "SOPDT",
    "SPEC_KINDS",
    "HigherOrderPDT",
    "LagCascade",
    "Plant",
    "PlantStepper",
    "ReferenceCircuit",
    "StateSpaceRealization",
    "StepResponse",
    "TransferFunctionPlant",
    "UnderdampedSOPDT",
    "UnstableFOPDT",
    "ZeroSOPDT",
    "as_plant",
    "parse_plant_spec",
    "plant_from_control",
    "simulate_response",
    "step_response",
]
