"""The ``[[leaf]]`` and ``[supports]`` tables of a spring file: validation and writing.

Keys (SI units; README "Spring file keys"): per leaf ``kind``, ``length`` or ``front_length`` +
``rear_length``, ``center_thickness`` + ``tip_thickness`` or a ``[leaf.profile]`` table (``s``,
``thickness``, optional ``width``), ``free_camber``, ``eye_diameter`` (main leaf), ``liner_length``,
``liner_thickness``, ``liner_modulus``, ``liner_friction``; ``[supports]`` ``front``, ``rear`` ("roller",
"pin", "shackle"), ``shackle_length``, ``shackle_angle``. A file with only the reference keys loads to
exactly the spring it always did. Every error names the file, the key, the value and the fix.
"""
from __future__ import annotations

import math
import warnings

from .leaf import Leaf
from .shapes import rise_limit

LEAF_KEYS = {"kind", "length", "front_length", "rear_length", "center_thickness", "tip_thickness", "profile",
             "free_camber", "eye_diameter", "liner_length", "liner_thickness", "liner_modulus", "liner_friction"}
KINDS = ("main", "graduated", "rebound", "helper")
SUPPORT_TYPES = ("roller", "pin", "shackle")
SHACKLE_ANGLE_MAX = 80.0  # [deg] a link nearer horizontal than this carries no vertical load worth the name


def parse_leaves(raw_leaves, clamp, camber, width, number, fail, source, unknown):
    """Validated :class:`~leafspring.fem.spring.Leaf` tuple from the ``[[leaf]]`` tables.

    ``number(table, sect, key, ...)`` and ``fail(key, msg)`` are the loader's checkers (they raise
    SpringFileError naming the file); ``unknown(sect, key, known)`` handles a key the format does not
    know (an error with a did-you-mean, or a warning when the loader allows unknown keys).
    """
    leaves = []
    seen_rebound = False
    for i, t in enumerate(raw_leaves):
        sect = f"leaf[{i + 1}]"
        for key in t:
            if key not in LEAF_KEYS:
                unknown(sect, key, LEAF_KEYS)
        kind = t.get("kind", "main" if i == 0 else "graduated")
        if kind not in KINDS:
            fail(f"{sect}.kind", f"value {kind!r} is not a leaf kind; use one of {', '.join(KINDS)}")
        if (i == 0) != (kind == "main"):
            fix = 'remove kind or write kind = "main"' if i == 0 else "use graduated, rebound or helper"
            fail(f"{sect}.kind", f"value {kind!r}: leaf 1 and only leaf 1 is the main leaf; {fix}")
        if kind == "rebound":
            seen_rebound = True
        elif seen_rebound:
            fail(f"{sect}.kind", f"value {kind!r} after a rebound leaf; list the rebound leaves after the "
                                 f"graduated and helper ones")
        if "profile" in t:
            for key in ("length", "front_length", "rear_length", "center_thickness", "tip_thickness"):
                if key in t:
                    fail(f"{sect}.{key}", f"given together with [leaf.profile]; a profile leaf takes its extent "
                                          f"and thickness from the table: remove {key}")
            S, H, W = _profile(t["profile"], f"{sect}.profile", clamp, number, fail, unknown)
            front, rear = -S[0], S[-1]
            length, fl, rl = front + rear, front, rear
            import numpy as np

            h0 = float(np.interp(0.0, S, H))
            ht = min(H[0], H[-1])
            profile = (S, H, W)
        else:
            if "length" in t and ("front_length" in t or "rear_length" in t):
                fail(f"{sect}.length", "given together with front_length/rear_length; give either length "
                                       "(tip to tip, symmetric) or front_length and rear_length, not both: "
                                       "remove length")
            if "length" in t:
                length = number(t, sect, "length")
                fl = rl = None
                front = rear = 0.5 * length
            elif "front_length" in t or "rear_length" in t:
                fl = number(t, sect, "front_length")
                rl = number(t, sect, "rear_length")
                front, rear, length = fl, rl, fl + rl
            else:
                fail(f"{sect}.length", "missing; add length (tip to tip) or front_length and rear_length [m], "
                                       "or a [leaf.profile] table")
            h0 = number(t, sect, "center_thickness")
            ht = number(t, sect, "tip_thickness")
            if ht > h0:
                fail(f"{sect}.tip_thickness", f"value {ht!r} is above center_thickness {h0!r}; "
                                              f"a parabolic leaf tapers, so it must be <= {h0!r}")
            profile = None
            for key, half in (("length" if fl is None else "front_length", front),
                              ("length" if fl is None else "rear_length", rear)):
                if half <= 0.5 * clamp:
                    full = 2 * half if fl is None else half
                    lim = clamp if fl is None else 0.5 * clamp
                    fail(f"{sect}.{key}", f"value {full!r} must exceed "
                                          f"{'geometry.clamp_length' if fl is None else 'half geometry.clamp_length'}"
                                          f" {lim!r}")
        liner = number(t, sect, "liner_length", positive=False, lo=0.0) if "liner_length" in t else 0.0
        half_free = min(front, rear) - 0.5 * clamp
        if liner > half_free:
            fail(f"{sect}.liner_length", f"value {liner!r} is longer than the half-leaf outside the clamp "
                                         f"({half_free!r} m); allowed range 0 <= liner_length <= {half_free!r}")
        if i == 0 and liner > 0:
            warnings.warn(f"{source}: leaf[1].liner_length ignored: leaf 1 is the lowest leaf, liners sit "
                          f"under the tips of the leaves above it", stacklevel=3)
            liner = 0.0
        lt = lm = lmu = None
        for key in ("liner_thickness", "liner_modulus", "liner_friction"):
            if key in t and not liner > 0:
                fail(f"{sect}.{key}", f"given without a liner; add liner_length > 0 to {sect} or remove {key}")
        if "liner_thickness" in t:
            lt = number(t, sect, "liner_thickness")
        if "liner_modulus" in t:
            lm = number(t, sect, "liner_modulus")
        if "liner_friction" in t:
            lmu = number(t, sect, "liner_friction", positive=False, lo=0.0)
        if liner > 0 and kind == "rebound":
            fail(f"{sect}.liner_length", "liners are modelled under the tips of the leaves above the main leaf; "
                                         "a rebound leaf cannot carry one here: remove liner_length")
        eye = 0.0
        if "eye_diameter" in t:
            eye = number(t, sect, "eye_diameter", positive=False, lo=0.0)
            if eye > 0 and kind != "main":
                fail(f"{sect}.eye_diameter", "only the main leaf (leaf 1) has eyes; remove eye_diameter here")
        fc = None
        if "free_camber" in t:
            fc = number(t, sect, "free_camber", positive=False)
            lim = rise_limit(front, rear)
            if abs(fc) >= lim:
                fail(f"{sect}.free_camber", f"value {fc!r} is too large for the leaf's halves {front!r}, {rear!r} m; "
                                            f"a circular arc of those lengths needs |free_camber| < {lim:.4g}")
        if i > 0:
            below = _leaf_below(leaves, kind)
            bf, br = below.half_lengths
            if not (front < bf or rear < br) or front > bf or rear > br:
                what = "rebound leaves get shorter downward" if kind == "rebound" else "leaves must get shorter upward"
                if fl is None and profile is None and below.front_length is None:
                    fail(f"{sect}.length", f"value {length!r} is not shorter than the leaf below it "
                                           f"(leaf[{leaves.index(below) + 1}].length = {below.length!r}); {what}")
                fail(f"{sect}", f"halves {front!r} (front), {rear!r} (rear) m are not within the halves "
                                f"{bf!r}, {br!r} m of leaf[{leaves.index(below) + 1}]; {what}")
        leaves.append(Leaf(length, h0, ht, liner, kind, fl, rl, profile, fc, eye, lt, lm, lmu))
    lf0 = leaves[0]
    if camber > 0 and lf0.free_camber is None:
        a, b = lf0.half_lengths
        if lf0.front_length is None and lf0.profile is None:
            limit = lf0.length / math.pi  # a half circle: the largest rise an arc of that length can have
        else:
            limit = rise_limit(a, b)
        if camber >= limit:
            fail("geometry.camber", f"value {camber!r} is too large for leaf 1's length "
                                    f"{lf0.length!r}; a circular arc of that length needs camber < {limit:.4g}")
    return tuple(leaves)


def _leaf_below(leaves, kind):
    """The leaf a new leaf of ``kind`` lies on (the last graduated one, or leaf 1 / the last rebound one)."""
    if kind == "rebound":
        reb = [lf for lf in leaves if lf.kind == "rebound"]
        return reb[-1] if reb else leaves[0]
    return [lf for lf in leaves if lf.kind != "rebound"][-1]


def _profile(tab, sect, clamp, number, fail, unknown):
    """(s, thickness, width-or-None) tuples of a ``[leaf.profile]`` table, validated."""
    if not isinstance(tab, dict):
        fail(sect, f"must be a table ([leaf.profile] with arrays s, thickness, optional width), found "
                   f"{type(tab).__name__}")
    for key in tab:
        if key not in ("s", "thickness", "width"):
            unknown(sect, key, ("s", "thickness", "width"))

    def array(key):
        if key not in tab:
            fail(f"{sect}.{key}", "missing; a profile needs arrays s [m] and thickness [m] of equal length")
        v = tab[key]
        if not isinstance(v, list) or len(v) < 2:
            fail(f"{sect}.{key}", f"value {v!r} must be an array of at least 2 numbers")
        out = []
        for j, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(float(x)):
                fail(f"{sect}.{key}", f"entry {j + 1} ({x!r}) is not a finite number")
            out.append(float(x))
        return tuple(out)

    S = array("s")
    H = array("thickness")
    W = array("width") if "width" in tab else None
    for key, arr in (("thickness", H), ("width", W)):
        if arr is None:
            continue
        if len(arr) != len(S):
            fail(f"{sect}.{key}", f"has {len(arr)} entries but s has {len(S)}; give one value per station")
        for j, x in enumerate(arr):
            if not x > 0:
                fail(f"{sect}.{key}", f"entry {j + 1} ({x!r}) must be > 0 [m]")
    for j in range(1, len(S)):
        if not S[j] > S[j - 1]:
            fail(f"{sect}.s", f"not strictly increasing: entry {j + 1} ({S[j]!r}) <= entry {j} ({S[j - 1]!r}); "
                              f"list the stations from the front tip (s < 0) to the rear tip (s > 0) without repeats")
    if not (S[0] < -0.5 * clamp and S[-1] > 0.5 * clamp):
        fail(f"{sect}.s", f"runs from {S[0]!r} to {S[-1]!r} m; a leaf must reach past both clamp edges "
                          f"(s[0] < {-0.5 * clamp!r}, s[-1] > {0.5 * clamp!r})")
    return S, H, W


def parse_supports(tab, number, fail, source, unknown):
    """Keyword arguments of SpringSpec from the optional ``[supports]`` table."""
    if tab is None:
        return {}
    if not isinstance(tab, dict):
        fail("[supports]", f"must be a table, found {type(tab).__name__}")
    known = {"front", "rear", "shackle_length", "shackle_angle", "clamp_x"}
    for key in tab:
        if key not in known:
            unknown("supports", key, known)
    out = {}
    for end in ("front", "rear"):
        v = tab.get(end, "roller")
        if v not in SUPPORT_TYPES:
            fail(f"supports.{end}", f"value {v!r} is not a support type; use one of {', '.join(SUPPORT_TYPES)}")
        out[f"support_{end}"] = v
    cx = tab.get("clamp_x", "held")
    if cx not in ("held", "free"):
        fail("supports.clamp_x", f"value {cx!r} is not a clamp condition; use \"held\" (the rig's clamp does not "
                                 f"move horizontally) or \"free\" (it may: the pins and shackles locate the spring)")
    out["clamp_x"] = cx
    if "shackle" in (out["support_front"], out["support_rear"]):
        if "shackle_length" not in tab:
            end = "front" if out["support_front"] == "shackle" else "rear"
            fail("supports.shackle_length", f"missing; supports.{end} = \"shackle\" needs the link's pin-to-pin "
                                            f"length: add shackle_length = ... [m] to [supports]")
        out["shackle_length"] = number(tab, "supports", "shackle_length")
        if "shackle_angle" in tab:
            out["shackle_angle"] = number(tab, "supports", "shackle_angle", positive=False,
                                          lo=-SHACKLE_ANGLE_MAX, hi=SHACKLE_ANGLE_MAX)
    else:
        for key in ("shackle_length", "shackle_angle"):
            if key in tab:
                warnings.warn(f"{source}: supports.{key} ignored: neither support is a shackle", stacklevel=3)
    return out


def leaf_toml(lf) -> list:
    """Spring-file lines of a leaf that uses the issue-16 keys (round-trips through the loader)."""
    lines = ["[[leaf]]", f"kind = {lf.kind!r}".replace("'", '"')]
    if lf.profile is None:
        if lf.front_length is None:
            lines.append(f"length = {lf.length!r}")
        else:
            lines += [f"front_length = {lf.front_length!r}", f"rear_length = {lf.rear_length!r}"]
        lines += [f"center_thickness = {lf.center_thickness!r}", f"tip_thickness = {lf.tip_thickness!r}"]
    for key in ("free_camber", "liner_thickness", "liner_modulus", "liner_friction"):
        v = getattr(lf, key)
        if v is not None:
            lines.append(f"{key} = {v!r}")
    if lf.eye_diameter > 0:
        lines.append(f"eye_diameter = {lf.eye_diameter!r}")
    if lf.liner_length > 0:
        lines.append(f"liner_length = {lf.liner_length!r}")
    if lf.profile is not None:
        S, H, W = lf.profile
        lines += ["[leaf.profile]", f"s = {list(S)!r}", f"thickness = {list(H)!r}"]
        if W is not None:
            lines.append(f"width = {list(W)!r}")
    return lines


def supports_toml(spec) -> list:
    lines = ["[supports]", f'front = "{spec.support_front}"', f'rear = "{spec.support_rear}"']
    if spec.shackle_length is not None:
        lines += [f"shackle_length = {spec.shackle_length!r}", f"shackle_angle = {spec.shackle_angle!r}"]
    if spec.clamp_x != "held":
        lines.append(f'clamp_x = "{spec.clamp_x}"')
    return lines
