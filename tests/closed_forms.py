"""Exact relay limit cycles (identification-methods.md §1.2-1.5), written independently of the code."""

from __future__ import annotations

import math

from scipy.optimize import brentq


def fopdt_ideal(K, T1, D, h):
    """(amplitude, period) of K e^{-Ds}/(T1 s+1) under an ideal relay of height h."""
    return K * h * (1 - math.exp(-D / T1)), 2 * T1 * math.log(2 * math.exp(D / T1) - 1)


def fopdt_hysteresis(K, T1, D, h, eps):
    a = K * h - (K * h - eps) * math.exp(-D / T1)
    return a, 2 * (D + T1 * math.log((K * h + a) / (K * h - eps)))


def fopdt_asymmetric(K, T1, D, h1, h2, eps):
    """(ymax, ymin, time with u = -h2, time with u = +h1) for a relay +h1 / -h2."""
    e = math.exp(-D / T1)
    ymax = K * h1 - (K * h1 - eps) * e
    ymin = -K * h2 + (K * h2 - eps) * e
    t_off = D + T1 * math.log((ymax + K * h2) / (K * h2 - eps))
    t_on = D + T1 * math.log((K * h1 - ymin) / (K * h1 - eps))
    return ymax, ymin, t_off, t_on


def sopdt_ideal(K, T1, D, h):
    """Double pole K e^{-Ds}/(T1 s+1)^2: solve the switching equation for the half period."""

    def switching(p):
        q = math.exp(-p)
        c = p * q / (1 + q)
        x = p - D / T1
        return (1 + x - c) * math.exp(-x) - (1 + q) / 2

    # the root has x = p - D/T1 in (c, p]: bracket p just above D/T1 and far out
    p = brentq(switching, D / T1 + 1e-12, D / T1 + 50.0, xtol=1e-15, rtol=1e-15)
    q = math.exp(-p)
    c = p * q / (1 + q)
    return K * h * (2 * math.exp(-c) / (1 + q) - 1), 2 * p * T1


def ipdt_ideal(K, D, h):
    return K * h * D, 4 * D


def ufopdt_ideal(K, T1, D, h):
    return K * h * (math.exp(D / T1) - 1), 2 * (D - T1 * math.log(2 - math.exp(D / T1)))


def ifopdt_amplitude(K, T1, h, period):
    """IFOPDT amplitude from its period (any D): a = K h T1 ln cosh(P/(4 T1))."""
    return K * h * T1 * math.log(math.cosh(period / (4 * T1)))
