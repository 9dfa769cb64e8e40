"""Deprecated location of the certificate: see :mod:`ptcot_opt.certify`."""

from __future__ import annotations

from .certify import BoundViolation, Certificate, HazardRecord, check_bounds, verify

__all__ = ["BoundViolation", "Certificate", "HazardRecord", "check_bounds", "verify"]
