"""The state schema and the object API that controllers use to read it.

A state is a plain dict (see the project's schema): ``<entity>`` -> list of [x, y]
box centres (pixels, y grows downward), ``<entity>_size`` -> list of [w, h],
``<entity>_velocity`` -> list of [dx, dy] per decision tick, optionally
``<entity>_orientation`` -> list of small ints, and the meta keys ``score`` ([n]),
``won`` and ``lost`` (bools).

LLM-written controllers find :func:`objects` in their namespace and call
``objects(state)`` to get an :class:`Objects` collection of :class:`Obj` boxes.
The collection is built lazily, one category at a time on first access, so a
controller that only asks for two categories pays for those two only. The state is
never modified. :data:`OBJECT_API_TEXT` describes the API for prompts.
"""
from __future__ import annotations

import math
import numbers
from typing import Any, Iterator, Sequence

__all__ = [
    "CONVENTIONS",
    "ENTITY_SUFFIXES",
    "META_KEYS",
    "OBJECT_API_TEXT",
    "Obj",
    "Objects",
    "ReferenceObj",
    "ReferenceObjects",
    "objects",
    "objects_for",
    "reference_objects",
    "split_key",
]

#: The two state conventions (see :mod:`c2c.envs.atari`): c2c's documented schema, and the
#: reference implementation's, with the object API its programs saw.
CONVENTIONS = ("c2c", "reference")

#: Field suffixes of per-entity keys: ``ball_size``, ``ball_velocity``, ``ball_orientation``.
ENTITY_SUFFIXES = ("size", "velocity", "orientation")
#: Keys that describe the episode rather than an entity.
META_KEYS = ("score", "won", "lost")

_SEQUENCE_TYPES = frozenset((list, tuple))
_FAST_NUMBER_TYPES = frozenset((int, float))
_ZERO_PAIR = (0, 0)
_MEMO_LIMIT = 4096
_FIELD_KEYS: dict[str, tuple[str, str, str] | None] = {}
_new = object.__new__


def split_key(key: str) -> tuple[str, str | None]:
    """Split a state key into ``(category, field)``.

    The field is one of :data:`ENTITY_SUFFIXES` when the key ends in ``_<suffix>``,
    otherwise None and the whole key is the category: ``"ball_velocity"`` ->
    ``("ball", "velocity")``, ``"enemy_missile_size"`` -> ``("enemy_missile", "size")``,
    ``"enemy_missile"`` -> ``("enemy_missile", None)``. Meta keys split like any other
    (``"score"`` -> ``("score", None)``); test them against :data:`META_KEYS`.
    """
    category, sep, field = key.rpartition("_")
    if sep and category and field in ENTITY_SUFFIXES:
        return category, field
    return key, None


def _is_entity_key(key: Any) -> bool:
    """True if ``key`` names a category's position list (not a field, not a meta key)."""
    return isinstance(key, str) and key not in META_KEYS and split_key(key)[1] is None


def _field_keys(category: str) -> tuple[str, str, str] | None:
    """The size, velocity and orientation keys of ``category``; None if it is no entity key.

    Memoised in :data:`_FIELD_KEYS` (bounded) because it runs on every first access.
    """
    keys = _FIELD_KEYS.get(category, False)
    if keys is False:
        keys = None
        if _is_entity_key(category):
            keys = tuple(f"{category}_{suffix}" for suffix in ENTITY_SUFFIXES)
        if len(_FIELD_KEYS) >= _MEMO_LIMIT:
            _FIELD_KEYS.clear()
        _FIELD_KEYS[category] = keys
    return keys


def _is_number(value: Any) -> bool:
    """True for a real number that is not a bool."""
    kind = type(value)
    return kind in _FAST_NUMBER_TYPES or (kind is not bool and isinstance(value, numbers.Real))


def _pair(value: Any) -> tuple | list | None:
    """``value`` itself if it is a list or tuple of two numbers, else None."""
    if type(value) in _SEQUENCE_TYPES and len(value) == 2:
        a, b = value
        if (type(a) in _FAST_NUMBER_TYPES and type(b) in _FAST_NUMBER_TYPES) or (
                _is_number(a) and _is_number(b)):
            return value
    return None


def _list(value: Any) -> list | tuple:
    """``value`` if it is a list or tuple, else an empty tuple."""
    return value if type(value) in _SEQUENCE_TYPES else ()


class Obj:
    """One box of a state: centre ``x, y``, size ``w, h``, velocity ``dx, dy`` per tick.

    ``index`` is the instance's position in its category's list in the state.
    ``orientation`` is None when the state gives none. Edges follow the y-down
    convention: ``top = y - h/2`` is the smaller y.
    """

    __slots__ = ("category", "index", "x", "y", "w", "h", "dx", "dy", "orientation")

    def __init__(self, category: str, index: int, x: float, y: float,
                 w: float = 0, h: float = 0, dx: float = 0, dy: float = 0,
                 orientation: int | None = None):
        self.category = category
        self.index = index
        self.x = x
        self.y = y
        self.w = w
        self.h = h
        self.dx = dx
        self.dy = dy
        self.orientation = orientation

    @property
    def left(self) -> float:
        """Smallest x of the box."""
        return self.x - self.w / 2

    @property
    def right(self) -> float:
        """Largest x of the box."""
        return self.x + self.w / 2

    @property
    def top(self) -> float:
        """Smallest y of the box (highest on screen)."""
        return self.y - self.h / 2

    @property
    def bottom(self) -> float:
        """Largest y of the box (lowest on screen)."""
        return self.y + self.h / 2

    def distance_to(self, other: Obj | None) -> float:
        """Euclidean distance between the centres; ``inf`` if ``other`` is None."""
        if other is None:
            return math.inf
        return math.hypot(other.x - self.x, other.y - self.y)

    def touches(self, other: Obj | None, margin: float = 0) -> bool:
        """True if the boxes overlap, touch, or are within ``margin`` pixels on both axes."""
        if other is None:
            return False
        return (abs(other.x - self.x) <= (self.w + other.w) / 2 + margin
                and abs(other.y - self.y) <= (self.h + other.h) / 2 + margin)

    def _closing_rate(self, other: Obj) -> float:
        """(c_other - c_self) . (v_self - v_other): positive when the centres get closer."""
        return ((other.x - self.x) * (self.dx - other.dx)
                + (other.y - self.y) * (self.dy - other.dy))

    def approaching(self, other: Obj | None) -> bool:
        """True if the current relative velocity brings the two centres closer."""
        return other is not None and self._closing_rate(other) > 0

    def past(self, other: Obj | None) -> bool:
        """True if the two are moving apart and do not touch: this one has gone by ``other``."""
        return other is not None and self._closing_rate(other) < 0 and not self.touches(other)

    def __repr__(self) -> str:
        text = (f"Obj({self.category}[{self.index}] x={self.x:g} y={self.y:g} "
                f"w={self.w:g} h={self.h:g} dx={self.dx:g} dy={self.dy:g}")
        if self.orientation is not None:
            text += f" orientation={self.orientation}"
        return text + ")"


def _read_carefully(category: str, i: int, position: Any, sizes: Sequence,
                    velocities: Sequence, orientations: Sequence) -> Obj | None:
    """Instance ``i`` of ``category`` with every field checked; None if the position is malformed.

    A missing or malformed size or velocity reads as (0, 0), a missing or
    non-numeric orientation as None.
    """
    if _pair(position) is None:
        return None
    x, y = position
    w, h = (i < len(sizes) and _pair(sizes[i])) or _ZERO_PAIR
    dx, dy = (i < len(velocities) and _pair(velocities[i])) or _ZERO_PAIR
    orientation = orientations[i] if i < len(orientations) else None
    if orientation is not None and not _is_number(orientation):
        orientation = None
    return Obj(category, i, x, y, w, h, dx, dy, orientation)


class Objects:
    """The objects of one state, by category, built lazily on first access."""

    __slots__ = ("_state", "_built")

    def __init__(self, state: dict):
        self._state = state
        self._built: dict[str, list[Obj]] = {}

    def _category(self, category: str) -> list[Obj]:
        """The (cached) list of objects of ``category``; empty if it is absent or not an entity."""
        built = self._built.get(category)
        if built is None:
            self.get(category)
            built = self._built[category]
        return built

    def _build(self, category: str) -> list[Obj]:
        """Read the objects of ``category`` from the state, skipping malformed positions.

        Well-formed instances take an inlined fast path; anything unusual (short lists,
        non-pairs, other number types) goes through :func:`_read_carefully`. (A size or
        velocity given as some other iterable of two plain numbers, such as a range, is
        read as those two numbers by the fast path, as it always has been.)
        """
        state = self._state
        positions = state.get(category)
        if type(positions) not in _SEQUENCE_TYPES:
            return []
        keys = _FIELD_KEYS.get(category) or _field_keys(category)
        if keys is None:
            return []
        sizes = state.get(keys[0], ())
        velocities = state.get(keys[1], ())
        orientations = state.get(keys[2], ())
        if not (type(sizes) in _SEQUENCE_TYPES and type(velocities) in _SEQUENCE_TYPES
                and type(orientations) in _SEQUENCE_TYPES):
            sizes, velocities, orientations = _list(sizes), _list(velocities), _list(orientations)
        n_orientations = len(orientations)
        out = []
        for i, position in enumerate(positions):
            try:
                x, y = position
                w, h = sizes[i]
                dx, dy = velocities[i]
            except (TypeError, ValueError, IndexError):
                obj = _read_carefully(category, i, position, sizes, velocities, orientations)
            else:
                orientation = orientations[i] if i < n_orientations else None
                if (type(position) in _SEQUENCE_TYPES
                        and type(x) in _FAST_NUMBER_TYPES and type(y) in _FAST_NUMBER_TYPES
                        and type(w) in _FAST_NUMBER_TYPES and type(h) in _FAST_NUMBER_TYPES
                        and type(dx) in _FAST_NUMBER_TYPES and type(dy) in _FAST_NUMBER_TYPES
                        and (orientation is None or type(orientation) in _FAST_NUMBER_TYPES)):
                    # Obj(...) without the type call and __init__ frame (same fields).
                    obj = _new(Obj)
                    obj.category = category
                    obj.index = i
                    obj.x = x
                    obj.y = y
                    obj.w = w
                    obj.h = h
                    obj.dx = dx
                    obj.dy = dy
                    obj.orientation = orientation
                else:
                    obj = _read_carefully(category, i, position, sizes, velocities, orientations)
            if obj is not None:
                out.append(obj)
        return out

    def get(self, category: str) -> Obj | None:
        """The first object of ``category``, or None if there is none.

        Every category is built here, on first access. The commonest one, a single
        instance given as lists of plain ints and floats (a player, a ball), takes a
        shortcut that makes the same :class:`Obj` as :meth:`_build` without its loop;
        anything else goes to :meth:`_build`.
        """
        built = self._built.get(category)
        if built is not None:
            return built[0] if built else None
        state = self._state
        try:
            size_key, velocity_key, orientation_key = _FIELD_KEYS[category]
            sizes, velocities = state[size_key], state[velocity_key]
        except (KeyError, TypeError):
            pass  # a category seen for the first time, not an entity, or without sizes or velocities
        else:
            positions = state.get(category)
            orientations = state.get(orientation_key, ())
            if (type(positions) is list and type(sizes) is list and type(velocities) is list
                    and (type(orientations) is tuple or type(orientations) is list)
                    and len(positions) == 1 and sizes and velocities):
                position, size, velocity = positions[0], sizes[0], velocities[0]
                if ((type(position) is list or type(position) is tuple)
                        and (type(size) is list or type(size) is tuple)
                        and (type(velocity) is list or type(velocity) is tuple)):
                    try:
                        x, y = position
                        w, h = size
                        dx, dy = velocity
                    except ValueError:
                        pass
                    else:
                        orientation = orientations[0] if orientations else None
                        if ((type(x) is float or type(x) is int) and (type(y) is float or type(y) is int)
                                and (type(w) is int or type(w) is float) and (type(h) is int or type(h) is float)
                                and (type(dx) is float or type(dx) is int) and (type(dy) is float or type(dy) is int)
                                and (orientation is None or type(orientation) in _FAST_NUMBER_TYPES)):
                            obj = _new(Obj)     # the stores of _build's fast path, index 0
                            obj.category = category
                            obj.index = 0
                            obj.x = x
                            obj.y = y
                            obj.w = w
                            obj.h = h
                            obj.dx = dx
                            obj.dy = dy
                            obj.orientation = orientation
                            self._built[category] = [obj]
                            return obj
        built = self._built[category] = self._build(category)
        return built[0] if built else None

    def all(self, category: str) -> list[Obj]:
        """Every object of ``category`` in state order (a new list, possibly empty)."""
        return list(self._category(category))

    def categories(self) -> list[str]:
        """Names of the categories that have at least one object, in the state's key order."""
        return [key for key in self._state if _field_keys(key) and self._category(key)]

    def nearest(self, obj: Obj | None, category: str | None = None) -> Obj | None:
        """The object closest to ``obj`` by centre distance, optionally of one category.

        ``obj`` itself (same category and index) is never returned; None if no other
        object qualifies or ``obj`` is None. Ties go to the first in iteration order.
        """
        if obj is None:
            return None
        candidates = self._category(category) if category is not None else self
        best, best_d2 = None, math.inf
        for other in candidates:
            if other is obj or (other.category == obj.category and other.index == obj.index):
                continue
            d2 = (other.x - obj.x) ** 2 + (other.y - obj.y) ** 2
            if d2 < best_d2:
                best, best_d2 = other, d2
        return best

    def __iter__(self) -> Iterator[Obj]:
        for category in self.categories():
            yield from self._category(category)

    def __len__(self) -> int:
        return sum(len(self._category(category)) for category in self.categories())

    @property
    def score(self) -> float:
        """The score as a number (``state["score"][0]``); 0 if absent or malformed."""
        score = self._state.get("score", 0)
        if type(score) in _SEQUENCE_TYPES:
            score = score[0] if score else 0
        return score if _is_number(score) else 0

    @property
    def won(self) -> bool:
        """True when the state says the episode was won."""
        return bool(self._state.get("won", False))

    @property
    def lost(self) -> bool:
        """True when the state says the episode was lost."""
        return bool(self._state.get("lost", False))

    def __repr__(self) -> str:
        counts = ", ".join(f"{c}: {len(self._category(c))}" for c in self.categories())
        return f"Objects({counts})"


def objects(state: dict) -> Objects:
    """Read ``state`` (a dict in the c2c schema) as a collection of boxes; see OBJECT_API_TEXT."""
    # Objects(state) without the type call and __init__ frame (same fields).
    collection = _new(Objects)
    collection._state = state
    collection._built = {}
    return collection


class ReferenceObj(Obj):
    """An :class:`Obj` with the box tests of the reference implementation's object API.

    ``touches`` is strict (``<``, not ``<=``); ``approaching`` looks at ``other``'s
    velocity only: it is True when ``other`` moves towards this object's centre,
    ``(other.x - x) * other.dx + (other.y - y) * other.dy < 0``. The reference
    provides ``past`` without a published definition; here it is the mirror image:
    ``other`` moves away from this centre (that product > 0) and they do not touch.
    Both come from :class:`Obj` with this closing rate.
    """

    __slots__ = ()

    def touches(self, other: Obj | None, margin: float = 0) -> bool:
        if other is None:
            return False
        return (abs(other.x - self.x) < (self.w + other.w) / 2 + margin
                and abs(other.y - self.y) < (self.h + other.h) / 2 + margin)

    def _closing_rate(self, other: Obj) -> float:
        """(c_other - c_self) . (-v_other): positive when ``other`` moves towards this centre."""
        return -((other.x - self.x) * other.dx + (other.y - self.y) * other.dy)


def _reference_entity(key: Any, value: Any) -> bool:
    """True if ``key`` is a category for the reference's object API.

    Every key whose value is a non-empty list (or tuple) of [x, y] pairs, except
    keys starting with ``_``, the meta keys and ``*_size`` / ``*_velocity`` keys.
    A list with any element that is not a pair of numbers does not count.
    """
    return (isinstance(key, str) and not key.startswith("_") and key not in META_KEYS
            and not key.endswith(("_size", "_velocity"))
            and type(value) in _SEQUENCE_TYPES and len(value) > 0
            and all(_pair(v) is not None for v in value))


class ReferenceObjects(Objects):
    """The object API as the reference implementation's programs saw it (``conventions="reference"``).

    Categories are found by :func:`_reference_entity`, in state key order; a
    missing or malformed size or velocity entry reads 0; no orientations. Objects
    are :class:`ReferenceObj` (strict ``touches``, ``approaching`` by the other's
    velocity). ``x, y`` are used as the box centre, whatever the env put there.
    """

    __slots__ = ()

    def get(self, category: str) -> ReferenceObj | None:
        built = self._built.get(category)
        if built is None:
            built = self._built[category] = self._build(category)
        return built[0] if built else None

    def _build(self, category: str) -> list[ReferenceObj]:
        state = self._state
        positions = state.get(category)
        if not _reference_entity(category, positions):
            return []
        sizes = _list(state.get(category + "_size", ()))
        velocities = _list(state.get(category + "_velocity", ()))
        out = []
        for i, (x, y) in enumerate(positions):
            w, h = (i < len(sizes) and _pair(sizes[i])) or _ZERO_PAIR
            dx, dy = (i < len(velocities) and _pair(velocities[i])) or _ZERO_PAIR
            out.append(ReferenceObj(category, i, x, y, w, h, dx, dy))
        return out

    def categories(self) -> list[str]:
        return [key for key in self._state if self._category(key)]


def reference_objects(state: dict) -> ReferenceObjects:
    """``objects(state)`` with the reference implementation's object API (see :class:`ReferenceObjects`)."""
    return ReferenceObjects(state)


def objects_for(conventions: str):
    """The ``objects`` function a program finds in its namespace under ``conventions``."""
    if conventions == "c2c":
        return objects
    if conventions == "reference":
        return reference_objects
    raise ValueError(f"unknown conventions {conventions!r}; known: {', '.join(CONVENTIONS)}")


OBJECT_API_TEXT = """\
OBJECT API (optional; reading the raw state dict works too)
`objects` is already defined in your namespace (do not import it). Call it once per
decision: objs = objects(state). It never changes the state.
Coordinates are pixels. (x, y) is the CENTRE of a box; x grows to the right and y grows
DOWNWARD, so a smaller y is higher on the screen. dx, dy are how far the centre moved since
the previous decision (per tick; positive dy means moving down).

The collection objs:
  objs.get("ball")         first object of that category, or None if there is none
  objs.all("pipe")         list of every object of that category in state order; [] if none
  objs.nearest(o)          the other object closest to o (centre distance); None if none
  objs.nearest(o, "pipe")  the same, among one category only; never returns o itself
  objs.categories()        list of category names that have at least one object
  for o in objs: ...       every object, category by category; len(objs) counts them
  objs.score               the score as a number (0 if the state has none)
  objs.won, objs.lost      True once the episode is won / lost
The keys "score", "won", "lost" and "<name>_size", "<name>_velocity", "<name>_orientation"
are not objects: they fill in the fields below.

Each object o (p is another object):
  o.category, o.index      category name, and position in that category's list
  o.x, o.y                 centre of the box
  o.w, o.h                 width and height (0 if the state gives no size)
  o.dx, o.dy               velocity per tick (0 if the state gives none)
  o.left, o.right          x - w/2 and x + w/2
  o.top, o.bottom          y - h/2 and y + h/2 (top is the smaller y)
  o.orientation            small int, or None if the state gives none
  o.distance_to(p)         straight-line distance between the centres
  o.touches(p, margin=0)   True if the boxes overlap or are within margin pixels on both axes
  o.approaching(p)         True if their current velocities bring the centres closer
  o.past(p)                True if they are moving apart and not touching (o has gone by p)
Passing None as p is safe: touches, approaching and past return False, distance_to returns
inf, and objs.nearest(None) returns None. Always check get() and nearest() for None.

Example fragment:
  objs = objects(state)
  me, ball = objs.get("player"), objs.get("ball")
  if me is None or ball is None:
      return "noop"
  threats = [b for b in objs.all("bullet") if b.approaching(me)]
  closest = objs.nearest(me, "bullet")
  if threats and closest.touches(me, margin=10):
      return "left" if closest.x > me.x else "right"
  return "up" if ball.y < me.top else "down" if ball.y > me.bottom else "noop"
"""
