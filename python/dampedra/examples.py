"""Named game states beside the paper's three cases (:meth:`dampedra.Game.paper_case`).

* ``"split_r_iii"``: the state of the paper's Fig. "changeR3" (the paper does not give its
  numbers): with u_A = 0.9 the attacker's third dominance region R_III has two separate
  parts P1 and P2; as u_A decreases P1 contracts and has vanished at u_A = 0.7, while P2
  keeps contracting. Found by a search over states near case 2 with the region code
  (connected components of the R_III cells of region maps), and checked in the tests at
  two resolutions.

Every example is a :class:`Example`: the game (u_A = 1, u_D = 2, mu = 1, target at the
origin) and the view in which to look at it.
"""

from __future__ import annotations

from dataclasses import dataclass
from .game import Game, Player

__all__ = ["Example", "example", "EXAMPLES"]


@dataclass(frozen=True)
class Example:
    """A named game state.

    Attributes
    ----------
    name : str
    game : Game
    extent : (xmin, xmax, ymin, ymax)
        The view that shows what the example is about.
    accels : tuple of float
        Attacker thrust bounds to compare (where the example is about u_A).
    description : str
    """

    name: str
    game: Game
    extent: tuple[float, float, float, float]
    accels: tuple[float, ...]
    description: str


def _game(xa: tuple[float, float], va: tuple[float, float], xd: tuple[float, float],
          vd: tuple[float, float]) -> Game:
    return Game(Player(xa, va, 1.0), Player(xd, vd, 2.0), 1.0)


#: The named examples.
EXAMPLES = {
    "split_r_iii": Example(
        name="split_r_iii",
        game=_game((-0.3825, 0.0337), (-0.1467, 0.1309), (-0.8156, 0.017), (1.7382, -0.1556)),
        extent=(-0.44, -0.372, 0.016, 0.064),
        accels=(1.0, 0.9, 0.8, 0.7),
        description=("R_III splits into two parts P1 and P2 at u_A = 0.9; P1 has vanished at u_A = 0.7 and P2 "
                     "keeps contracting (paper Fig. changeR3)"),
    ),
}


def example(name: str) -> Example:
    """The named example (see :data:`EXAMPLES`)."""
    if name not in EXAMPLES:
        raise ValueError(f"unknown example {name!r}; expected one of {sorted(EXAMPLES)}")
    return EXAMPLES[name]
