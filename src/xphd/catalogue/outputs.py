"""The outputs beyond the model's own (injury criteria), each declared once."""
from dataclasses import dataclass


__all__ = ["InjuryCriterion", "INJURY_CRITERIA", "HIC15", "HIC36", "criterion_named",
           "hic_name"]


@dataclass(frozen=True)
class InjuryCriterion:
    """An injury criterion of the impactor's deceleration.

    Attributes
    ----------
    name : str
        Its name in study files (``objective.minimise``) and records (best.json ``hic``).
    label : str
        How reports name it.
    window : float
        The longest time window of the HIC's integral [s].
    source : str
        Where the window comes from.
    """

    name: str
    label: str
    window: float
    source: str


HIC15 = InjuryCriterion("hic15", "HIC15", 0.015,
                        "windows up to 15 ms: FMVSS 208 since 2000 and ECE R127 "
                        "(pedestrian heads); not verified here")
HIC36 = InjuryCriterion("hic36", "HIC36", 0.036,
                        "windows up to 36 ms: FMVSS 208 before 2000; not verified "
                        "here")
#: name -> criterion, in report order.
INJURY_CRITERIA = {c.name: c for c in (HIC15, HIC36)}


def criterion_named(name):
    """The :class:`InjuryCriterion` of a name; ValueError naming the choices."""
    try:
        return INJURY_CRITERIA[name]
    except (KeyError, TypeError):
        raise ValueError(f"{name!r} is not an injury criterion; expected one of "
                         + ", ".join(INJURY_CRITERIA)) from None


def hic_name(window):
    """The criterion's name of a HIC window [s] ("hic36" for 0.036); HIC15's for a window
    no criterion names (a study's own ``hic_window``)."""
    for criterion in INJURY_CRITERIA.values():
        if criterion.window == window:
            return criterion.name
    return HIC15.name
