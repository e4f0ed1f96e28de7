"""Forward kinematics of a URDF's serial chains, standard library only (``xml.etree`` + ``math``).

>>> robot = load_urdf("urdf/yumi.urdf")
>>> arm = robot.chain("yumi_body", "gripper_r_base")
>>> arm.movable                     # ['yumi_joint_1_r', 'yumi_joint_2_r', 'yumi_joint_7_r', ...]
>>> pts = arm.points({"yumi_joint_1_r": 0.3, ...})   # or a list, one angle per movable joint
>>> pts[-1]                         # the tip's position in the base frame [m]
>>> J = arm.position_jacobian(q)    # 3 × len(arm.movable): d tip / d q

Why here: the animated replay (:mod:`tandem_client.animate`) draws the YuMi's arms from the
logged joint targets, and the client may not import anything outside the standard library
(no KDL, no urdfdom, no NumPy). The conventions are the URDF's, which are also what the
daemon's KDL chains use (docs/validation.md "URDF → KDL"):

- a joint's ``<origin xyz rpy>`` is the child link's frame in the parent link's frame at
  q = 0; ``rpy`` is roll about x, pitch about y, yaw about z of the parent's fixed axes, i.e.
  R = Rz(yaw) · Ry(pitch) · Rx(roll);
- a revolute (or continuous) joint then rotates the child by q about ``<axis>`` (in the joint
  frame, default ``1 0 0``, normalised here); a prismatic joint translates it by q · axis;
  a fixed joint adds its origin only;
- the frame of the tip is the product of these transforms from the base down the tree.

Limits, mimic joints, inertias and geometry are ignored: this is kinematics for drawing, and
the daemon validates targets with its own KDL chains. A malformed file, a missing link, a base
that is not an ancestor of the tip, or a floating/planar joint inside a chain raises
:class:`~tandem_client.InputError` naming the file and the joint.
"""

import math
import xml.etree.ElementTree as ET

from .errors import InputError

IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
MOVABLE = ("revolute", "continuous", "prismatic")
SUPPORTED = MOVABLE + ("fixed",)


def mat_mul(a, b):
    """Product of two 3×3 matrices (tuples of rows)."""
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))


def mat_vec(a, v):
    """3×3 matrix times a 3-vector."""
    return tuple(a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2] for i in range(3))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def rpy_matrix(roll, pitch, yaw):
    """URDF's rotation of ``rpy``: Rz(yaw) · Ry(pitch) · Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def axis_angle_matrix(axis, angle):
    """Rotation by ``angle`` about the unit vector ``axis`` (Rodrigues' formula)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    return ((c + x * x * t, x * y * t - z * s, x * z * t + y * s),
            (y * x * t + z * s, c + y * y * t, y * z * t - x * s),
            (z * x * t - y * s, z * y * t + x * s, c + z * z * t))


class Joint:
    """One URDF joint: ``name``, ``type``, ``parent``/``child`` link names, the origin as a
    rotation ``R`` (3×3) and translation ``p``, and the unit ``axis`` (in the joint frame)."""

    __slots__ = ("name", "type", "parent", "child", "R", "p", "axis")

    def __init__(self, name, type_, parent, child, R, p, axis):
        self.name, self.type, self.parent, self.child = name, type_, parent, child
        self.R, self.p, self.axis = R, p, axis

    def motion(self, q):
        """(R, p) of the child frame in the joint frame for joint value ``q`` (0 for fixed)."""
        if self.type in ("revolute", "continuous"):
            return axis_angle_matrix(self.axis, q), (0.0, 0.0, 0.0)
        if self.type == "prismatic":
            return IDENTITY, tuple(q * a for a in self.axis)
        return IDENTITY, (0.0, 0.0, 0.0)


class Frame:
    """A link frame in the chain's base frame: ``link`` name, rotation ``R``, position ``p``,
    and the ``joint`` that leads to it (None for the base)."""

    __slots__ = ("link", "joint", "R", "p")

    def __init__(self, link, joint, R, p):
        self.link, self.joint, self.R, self.p = link, joint, R, p


class Chain:
    """The joints from ``base`` down to ``tip``, in order; ``movable`` names the joints that
    take a value (revolute, continuous, prismatic), in chain order."""

    def __init__(self, base, tip, joints):
        self.base, self.tip, self.joints = base, tip, list(joints)
        self.movable = [j.name for j in self.joints if j.type in MOVABLE]

    def _values(self, q):
        if hasattr(q, "keys"):
            missing = [n for n in self.movable if n not in q]
            if missing:
                raise InputError("chain %s -> %s: no value for joint %s" % (self.base, self.tip, ", ".join(missing)))
            return [float(q[n]) for n in self.movable]
        q = [float(v) for v in q]
        if len(q) != len(self.movable):
            raise InputError("chain %s -> %s: %d joint values for %d movable joints"
                             % (self.base, self.tip, len(q), len(self.movable)))
        return q

    def frames(self, q):
        """Every link frame from the base (identity) to the tip, as :class:`Frame` objects in
        the base frame. ``q``: a mapping joint name → value, or one value per movable joint."""
        vals = iter(self._values(q))
        R, p = IDENTITY, (0.0, 0.0, 0.0)
        out = [Frame(self.base, None, R, p)]
        for j in self.joints:
            # parent frame · origin · motion(q)
            p = tuple(a + b for a, b in zip(mat_vec(R, j.p), p))
            R = mat_mul(R, j.R)
            Rm, pm = j.motion(next(vals) if j.type in MOVABLE else 0.0)
            p = tuple(a + b for a, b in zip(mat_vec(R, pm), p))
            R = mat_mul(R, Rm)
            out.append(Frame(j.child, j, R, p))
        return out

    def points(self, q):
        """The origins of the link frames after the base, down to the tip: one 3-D point per
        joint of the chain (a revolute joint's origin is the point it turns about)."""
        return [f.p for f in self.frames(q)[1:]]

    def position_jacobian(self, q, frames=None):
        """d(tip position)/dq, as 3 rows × len(movable) columns: for a revolute joint with world
        axis ω through point o the column is ω × (tip − o), for a prismatic one it is ω.
        ``frames``: :meth:`frames` of the same ``q`` when the caller has them already."""
        fr = frames if frames is not None else self.frames(q)
        tip = fr[-1].p
        cols = []
        prev = fr[0]
        for f in fr[1:]:
            j = f.joint
            if j.type in MOVABLE:
                # the joint frame (after the origin, before the motion) has the child's axis
                # direction for a revolute joint too: motion about the axis leaves it unchanged
                w = mat_vec(mat_mul(prev.R, j.R), j.axis)
                if j.type == "prismatic":
                    cols.append(w)
                else:
                    o = tuple(a + b for a, b in zip(mat_vec(prev.R, j.p), prev.p))
                    cols.append(cross(w, tuple(a - b for a, b in zip(tip, o))))
            prev = f
        return [[c[i] for c in cols] for i in range(3)]


def _floats(text, n, what):
    try:
        vals = [float(v) for v in (text or "").split()]
    except ValueError:
        vals = []
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise InputError("%s: expected %d finite numbers, got %r" % (what, n, text))
    return vals


class Robot:
    """A parsed URDF: ``links`` (set of names) and ``joints`` ({name: :class:`Joint`});
    :meth:`chain` builds a :class:`Chain`."""

    def __init__(self, path, links, joints):
        self.path, self.links, self.joints = path, links, joints
        self._by_child = {j.child: j for j in joints.values()}

    def chain(self, base, tip):
        """The chain of joints from link ``base`` down to link ``tip``."""
        for link in (base, tip):
            if link not in self.links:
                raise InputError("%s: no link '%s'" % (self.path, link))
        joints, link = [], tip
        while link != base:
            j = self._by_child.get(link)
            if j is None:
                raise InputError("%s: link '%s' is not an ancestor of '%s'" % (self.path, base, tip))
            if j.type not in SUPPORTED:
                raise InputError("%s: joint '%s' in chain %s -> %s is %s (only %s are supported)"
                                 % (self.path, j.name, base, tip, j.type, ", ".join(SUPPORTED)))
            joints.append(j)
            link = j.parent
        return Chain(base, tip, reversed(joints))


def load_urdf(path):
    """Parse a URDF file into a :class:`Robot` (links and joints; everything else ignored)."""
    path = str(path)
    try:
        root = ET.parse(path).getroot()
    except OSError as e:
        raise InputError("%s: cannot read (%s)" % (path, e.strerror)) from None
    except ET.ParseError as e:
        raise InputError("%s: not XML (%s)" % (path, e)) from None
    if root.tag != "robot":
        raise InputError("%s: not a URDF (root element <%s>, expected <robot>)" % (path, root.tag))
    links = {el.get("name") for el in root.findall("link")}
    joints, children = {}, {}
    for el in root.findall("joint"):
        name, type_ = el.get("name"), el.get("type")
        what = "%s: joint '%s'" % (path, name)
        parent, child = el.find("parent"), el.find("child")
        if not name or not type_ or parent is None or child is None:
            raise InputError("%s: needs a name, a type, <parent> and <child>" % what)
        parent, child = parent.get("link"), child.get("link")
        for link in (parent, child):
            if link not in links:
                raise InputError("%s: no link '%s'" % (what, link))
        if child in children:
            raise InputError("%s: link '%s' is already the child of joint '%s'" % (what, child, children[child]))
        children[child] = name
        origin = el.find("origin")
        xyz = _floats(origin.get("xyz", "0 0 0"), 3, what + " origin xyz") if origin is not None else [0.0] * 3
        rpy = _floats(origin.get("rpy", "0 0 0"), 3, what + " origin rpy") if origin is not None else [0.0] * 3
        axis_el = el.find("axis")
        axis = _floats(axis_el.get("xyz", "1 0 0"), 3, what + " axis") if axis_el is not None else [1.0, 0.0, 0.0]
        norm = math.sqrt(sum(a * a for a in axis))
        if type_ in MOVABLE and not norm > 0:
            raise InputError("%s: zero axis" % what)
        axis = tuple(a / norm for a in axis) if norm > 0 else (1.0, 0.0, 0.0)
        joints[name] = Joint(name, type_, parent, child, rpy_matrix(*rpy), tuple(xyz), axis)
    return Robot(path, links, joints)
