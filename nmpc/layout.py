"""Index maps of the QP: the decision vector (eq. 5) and the blocks of linear constraint rows."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DecisionLayout:
    """Index map of the decision vector (eq. 5)."""

    n_h: int
    n_f: int

    @property
    def n_total(self) -> int:
        return 5 * self.n_h + 3 * self.n_f + 4

    def acc(self, channel: int) -> slice:
        """Accelerations of channel 0..4 (c_x, c_y, c_z, theta_r, theta_p)."""
        return slice(channel * self.n_h, (channel + 1) * self.n_h)

    def foothold(self, axis: int) -> slice:
        """Footholds along axis 0..2 (x, y, z)."""
        start = 5 * self.n_h + axis * self.n_f
        return slice(start, start + self.n_f)

    @property
    def slack(self) -> slice:
        start = 5 * self.n_h + 3 * self.n_f
        return slice(start, start + 4)

    @property
    def blocks(self) -> tuple[slice, ...]:
        """The 8 blocks of eq. 12: five acceleration channels and three foothold axes."""
        return tuple(self.acc(c) for c in range(5)) + tuple(self.foothold(a) for a in range(3))


@dataclass(frozen=True)
class ConstraintRows:
    """Index map of the linear constraint rows, by block (as :class:`DecisionLayout` for the
    variables): ``height`` (CoM height band, one row per sample), ``roll`` and ``pitch`` (body
    angles at the end and the middle of each interval), ``dcm_x`` and ``dcm_y`` (eq. 10-11),
    ``step_x`` and ``step_y`` (foothold limits, one row per foothold)."""

    blocks: tuple[tuple[str, slice], ...]

    @classmethod
    def from_names(cls, names: tuple[str, ...]) -> ConstraintRows:
        """Blocks from row names ``block[index]``: consecutive rows of one block."""
        blocks: list[tuple[str, slice]] = []
        for i, name in enumerate(names):
            block = name.split("[")[0]
            if blocks and blocks[-1][0] == block:
                blocks[-1] = (block, slice(blocks[-1][1].start, i + 1))
            else:
                if any(b == block for b, _ in blocks):
                    raise ValueError(f"constraint block {block!r} is not contiguous")
                blocks.append((block, slice(i, i + 1)))
        return cls(tuple(blocks))

    def __getitem__(self, block: str) -> slice:
        for name, rows in self.blocks:
            if name == block:
                return rows
        raise KeyError(f"no constraint block {block!r}; blocks: {[b for b, _ in self.blocks]}")
