"""System identification: the 4-state LTI model (2.3) by N4SID."""

from ddtp.sysid.lti import DiscreteLTI, LTIModel
from ddtp.sysid.n4sid import N4SID

__all__ = ["N4SID", "DiscreteLTI", "LTIModel"]
