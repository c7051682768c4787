"""Packet ray casts (``rtcIntersect4/8/16``) into Embree, for the range sensor (Sec. III.B).

The paper reads its range image from a graphics depth buffer (Sec. III.B); we cast one ray per
pixel into Embree over the world's triangles. ``embreex`` (the wheel the project depends on)
calls ``rtcIntersect1`` once per ray. Embree's advice for primary rays - a camera's, i.e. our
sensor's, all from one point through neighbouring pixels - is ray packets with the coherent
flag. This module drives the shared library the ``embreex`` wheel ships (``embreex.libs/
libembree4*.so``, the same Embree) through ``ctypes`` for the scene and from numba for the
casts: one compiled loop fills a packet of K rays, calls ``rtcIntersectK`` through its
address, and reads the distances back, with no Python call per ray or per packet. The loop
runs without the GIL, so a helper thread casts while Python runs the guidance.

The scene is the one ``embreex`` builds (``rtcore_scene.EmbreeScene`` + ``TriangleMesh``):
a new device with the default configuration, a scene with ``RTC_SCENE_FLAG_ROBUST`` and the
default build quality, one triangle geometry whose vertex buffer is FLOAT3 with a 16-byte
stride and whose index buffer is UINT3. Each ray is set up as ``embreex`` sets it up for its
``DISTANCE`` query: ``tnear = 0``, ``tfar`` the caller's initial value (the sensor's
maximum range), ``mask = 0xFFFFFFFF``, ``time = 0``, ``flags = 0``, invalid geometry, primitive
and instance ids; the result is the ray's ``tfar`` afterwards.

Struct layouts (Embree 4.4, ``include/embree4/rtcore_ray.h``, ``rtcore_scene.h``,
``rtcore_common.h``): ``RTCRayHitK`` is ``RTCRayK`` (org_x, org_y, org_z, tnear, dir_x, dir_y,
dir_z, time, tfar: float[K]; mask, id, flags: unsigned[K]; 12 K words) followed by ``RTCHitK``
(Ng_x, Ng_y, Ng_z, u, v: float[K]; primID, geomID: unsigned[K]; instID[L][K] and, when the
library is built with instance arrays, instPrimID[L][K]), aligned to 4 K bytes (64 for K =
16). The ``valid`` mask is int[K], -1 for an active lane, 0 for an idle one.
``RTCIntersectArguments`` is {flags (enum, 4 bytes), feature_mask (enum, 4 bytes), context*,
filter*, intersect* (8 bytes each), and a float when built with RTC_MIN_WIDTH}; we set
flags = ``RTC_RAY_QUERY_FLAG_COHERENT`` (1 << 16) and feature_mask = ``RTC_FEATURE_FLAG_ALL``
(0xffffffff), the rest zero. The packet buffer is allocated larger than any of these variants
(``_HIT_WORDS_MAX``), so the optional fields never write past it.

Same distances: the packet and the single-ray traversal run the same triangle test, so the
distances agree with ``embreex`` to float rounding (tests/test_embree_packets.py checks every
ray of the benchmark frames within 1e-4 m; ``benchmarks/bench_sensor.py`` prints the largest
difference it meets). A packet's rays are independent: the distances do not depend on how a
batch is split into chunks or threads.

Loading (``PacketScene.build``) fails with ``PacketCasterUnavailable`` naming the reason (no
library next to ``embreex``, a missing symbol, a device or scene error, or a self-check ray
that does not come back where it must); ``noeflight.world.World`` then falls back to
``embreex`` and logs it once.
"""

from __future__ import annotations

import atexit
import ctypes
import glob
import os
import threading
import weakref
from typing import NamedTuple

import numpy as np
from llvmlite import ir
from numba import carray, types
from numba.extending import intrinsic

from noeflight._jit import njit

# Packet width: 16 rays (rtcIntersect16). On a CPU without AVX-512 Embree runs a 16-wide
# packet as two 8-wide halves inside the library; the layout below is written for any K.
PACKET = 16
RTC_SCENE_FLAG_ROBUST = 1 << 2  # what embreex's EmbreeScene sets (robust=True, its default)
RTC_GEOMETRY_TYPE_TRIANGLE = 0
RTC_BUFFER_TYPE_INDEX = 0
RTC_BUFFER_TYPE_VERTEX = 1
RTC_FORMAT_UINT3 = 0x5003
RTC_FORMAT_FLOAT3 = 0x9003
RTC_RAY_QUERY_FLAG_COHERENT = 1 << 16
RTC_FEATURE_FLAG_ALL = 0xFFFFFFFF
RTC_INVALID_GEOMETRY_ID = 0xFFFFFFFF
RTC_DEVICE_PROPERTY_VERSION = 0
# Words (4 bytes) of a packet buffer: valid[K] | arguments (16 words: 36 bytes at most are
# used) | RTCRayHitK. The hit holds 7 K words plus K per instance level (and K more per level
# with instance arrays); 8 levels with instance arrays = 23 K words, far above the default
# build's 1 level.
_VALID_WORDS = PACKET
_ARGS_WORDS = 16
_RAY_WORDS = 12 * PACKET
_HIT_WORDS_MAX = (7 + 2 * 8) * PACKET
_BUFFER_WORDS = _VALID_WORDS + _ARGS_WORDS + _RAY_WORDS + _HIT_WORDS_MAX
_ALIGN = 64  # bytes: RTCRayHit16's alignment (and a cache line)
# Offsets (words) inside the ray/hit block of one packet.
_ORG, _TNEAR, _DIR, _TIME, _TFAR = 0, 3 * PACKET, 4 * PACKET, 7 * PACKET, 8 * PACKET
_MASK, _ID, _FLAGS = 9 * PACKET, 10 * PACKET, 11 * PACKET
_PRIM, _GEOM, _INST = 17 * PACKET, 18 * PACKET, 19 * PACKET  # hit after the 12 K ray words


class PacketCasterUnavailable(RuntimeError):
    """The packet caster cannot be used here (the message says why)."""


class PacketBuffer(NamedTuple):
    """One thread's packet memory (64-byte aligned) and the addresses Embree is given.

    ``f32``/``u32``/``i32``: views of the ray/hit words (``valid`` is the mask's view);
    ``valid_addr``, ``rayhit_addr``, ``args_addr``: the addresses (int) of the mask, the
    RTCRayHitK and the RTCIntersectArguments inside ``raw`` (kept alive by this tuple)."""

    raw: np.ndarray
    valid: np.ndarray
    f32: np.ndarray
    u32: np.ndarray
    valid_addr: int
    rayhit_addr: int
    args_addr: int


def new_buffer() -> PacketBuffer:
    """A packet buffer with the coherent-ray arguments written in (see the module)."""
    raw = np.zeros(_BUFFER_WORDS * 4 + _ALIGN, dtype=np.uint8)
    start = (-raw.ctypes.data) % _ALIGN
    words = raw[start : start + _BUFFER_WORDS * 4].view(np.uint32)
    args = words[_VALID_WORDS : _VALID_WORDS + _ARGS_WORDS]
    args[0] = RTC_RAY_QUERY_FLAG_COHERENT  # flags
    args[1] = RTC_FEATURE_FLAG_ALL  # feature_mask; context, filter, intersect: NULL (zeros)
    block = words[_VALID_WORDS + _ARGS_WORDS :]
    base = words.ctypes.data
    return PacketBuffer(
        raw=raw,
        valid=words[:_VALID_WORDS].view(np.int32),
        f32=block.view(np.float32),
        u32=block,
        valid_addr=base,
        rayhit_addr=base + 4 * (_VALID_WORDS + _ARGS_WORDS),
        args_addr=base + 4 * _VALID_WORDS,
    )


@intrinsic
def _call_intersect(typingctx, fn, valid, scene, rayhit, args):
    """``fn(valid, scene, rayhit, args)``: a C function ``void (*)(const int*, RTCScene,
    RTCRayHitK*, RTCIntersectArguments*)`` called through its address; every argument is an
    address (uint64). Written as an intrinsic so that the address is a value of the compiled
    loop, not a constant baked into it (the numba cache stays valid in a new process, where
    the library loads elsewhere)."""
    sig = types.void(fn, valid, scene, rayhit, args)

    def codegen(context, builder, signature, llargs):
        vp = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp, vp, vp])
        f = builder.inttoptr(llargs[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(a, vp) for a in llargs[1:]])
        return context.get_dummy_value()

    return sig, codegen


@njit(nogil=True, cache=True)
def _cast_packets(fn, scene, valid_addr, rayhit_addr, args_addr, valid, f, u, o, d, out, i0, i1):
    """Rays i0..i1 of (o, d) in packets of PACKET: ``out[k]`` holds ray k's initial tfar
    and receives its tfar after the cast (unchanged when nothing is hit before it)."""
    K = PACKET
    inv = np.uint32(RTC_INVALID_GEOMETRY_ID)
    for s in range(i0, i1, K):
        n = min(K, i1 - s)
        for lane in range(K):
            if lane < n:
                k = s + lane
                valid[lane] = -1
                f[_ORG + lane] = o[k, 0]
                f[_ORG + K + lane] = o[k, 1]
                f[_ORG + 2 * K + lane] = o[k, 2]
                f[_TNEAR + lane] = 0.0
                f[_DIR + lane] = d[k, 0]
                f[_DIR + K + lane] = d[k, 1]
                f[_DIR + 2 * K + lane] = d[k, 2]
                f[_TIME + lane] = 0.0
                f[_TFAR + lane] = out[k]
                u[_MASK + lane] = inv  # 0xFFFFFFFF: every geometry
                u[_ID + lane] = 0
                u[_FLAGS + lane] = 0
                u[_PRIM + lane] = inv
                u[_GEOM + lane] = inv
                u[_INST + lane] = inv
            else:
                valid[lane] = 0
        _call_intersect(fn, valid_addr, scene, rayhit_addr, args_addr)
        for lane in range(n):
            out[s + lane] = f[_TFAR + lane]


# ------------------------------------------------------------------------------------------
# The caster thread (PacketScene.start / finish): a frame cast while Python runs on
# ------------------------------------------------------------------------------------------
# A helper thread that casts in Python must take the GIL when it wakes up and when its cast
# returns; each time the thread running the guidance hands the GIL over, and on a busy
# machine the hand-over waits for the OS to schedule the helper (measured: the guidance
# cycle on steep hills twice as long with a pool thread casting as without). This thread
# never takes the GIL after it starts: it waits in compiled code on a control block (atomic
# loads, stores and compare-and-swap on int64 words, sleeping POLL_US between looks) and casts
# the frame posted there. Whoever claims a posted frame first casts it: the thread, or the
# caller at finish() when the thread has not started it yet (the same distances either way).
POLL_US = 50  # how often the idle caster thread looks for a frame (us): a frame is ~500 us
_IDLE, _POSTED, _CLAIMED, _DONE, _STOP = 0, 1, 2, 3, 4
# control block words: state, origins address, directions address, out address, ray count
_CTRL_WORDS = 8


@intrinsic
def _atomic_load(typingctx, ctrl, i):
    """ctrl[i] read atomically (sequentially consistent); ctrl an int64 array."""
    sig = types.int64(ctrl, i)

    def codegen(context, builder, signature, llargs):
        ary = context.make_array(signature.args[0])(context, builder, llargs[0])
        ptr = builder.gep(ary.data, [llargs[1]])
        return builder.load_atomic(ptr, "seq_cst", 8)

    return sig, codegen


@intrinsic
def _atomic_store(typingctx, ctrl, i, value):
    """ctrl[i] = value, atomically (sequentially consistent)."""
    sig = types.void(ctrl, i, value)

    def codegen(context, builder, signature, llargs):
        ary = context.make_array(signature.args[0])(context, builder, llargs[0])
        ptr = builder.gep(ary.data, [llargs[1]])
        builder.store_atomic(llargs[2], ptr, "seq_cst", 8)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _atomic_cas(typingctx, ctrl, i, expected, new):
    """ctrl[i] = new if it equals expected (atomically); True when it did."""
    sig = types.boolean(ctrl, i, expected, new)

    def codegen(context, builder, signature, llargs):
        ary = context.make_array(signature.args[0])(context, builder, llargs[0])
        ptr = builder.gep(ary.data, [llargs[1]])
        res = builder.cmpxchg(ptr, llargs[2], llargs[3], "seq_cst", "seq_cst")
        return builder.extract_value(res, 1)

    return sig, codegen


@intrinsic
def _call_usleep(typingctx, fn, us):
    """``usleep(us)`` of the C library, through its address."""
    sig = types.void(fn, us)

    def codegen(context, builder, signature, llargs):
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(i32, [i32])
        f = builder.inttoptr(llargs[0], fnty.as_pointer())
        builder.call(f, [builder.trunc(llargs[1], i32)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _f32_pointer(typingctx, addr):
    """A float32 pointer from an address (for ``numba.carray``)."""
    sig = types.CPointer(types.float32)(addr)

    def codegen(context, builder, signature, llargs):
        return builder.inttoptr(llargs[0], context.get_value_type(signature.return_type))

    return sig, codegen


@njit(nogil=True, cache=True)
def _cast_posted(fn, scene, valid_addr, rayhit_addr, args_addr, valid, f, u, ctrl):
    """Cast the frame described by the control block (its arrays by address)."""
    n = ctrl[4]
    o = carray(_f32_pointer(ctrl[1]), (n, 3))
    d = carray(_f32_pointer(ctrl[2]), (n, 3))
    out = carray(_f32_pointer(ctrl[3]), (n,))
    _cast_packets(fn, scene, valid_addr, rayhit_addr, args_addr, valid, f, u, o, d, out, 0, n)


@njit(nogil=True, cache=True)
def _caster_thread(fn, scene, valid_addr, rayhit_addr, args_addr, valid, f, u, ctrl, sleep, poll):
    """The caster thread's whole life, without the GIL: cast what is posted until told to
    stop (see above)."""
    while True:
        state = _atomic_load(ctrl, 0)
        if state == _STOP:
            return
        if state == _POSTED and _atomic_cas(ctrl, 0, _POSTED, _CLAIMED):
            _cast_posted(fn, scene, valid_addr, rayhit_addr, args_addr, valid, f, u, ctrl)
            _atomic_store(ctrl, 0, _DONE)
        else:
            _call_usleep(sleep, poll)


@njit(nogil=True, cache=True)
def _post(ctrl, o_addr, d_addr, out_addr, n):
    """Describe a frame in the control block and post it (the addresses first)."""
    ctrl[1] = o_addr
    ctrl[2] = d_addr
    ctrl[3] = out_addr
    ctrl[4] = n
    _atomic_store(ctrl, 0, _POSTED)


@njit(nogil=True, cache=True)
def _claim_or_wait(fn, scene, valid_addr, rayhit_addr, args_addr, valid, f, u, ctrl, sleep):
    """The caller's finish(): cast the posted frame if the thread has not claimed it, or
    wait until the thread is done; the block is idle again on return. True: cast here."""
    here = _atomic_cas(ctrl, 0, _POSTED, _CLAIMED)
    if here:
        _cast_posted(fn, scene, valid_addr, rayhit_addr, args_addr, valid, f, u, ctrl)
    else:
        spins = 0
        while _atomic_load(ctrl, 0) != _DONE:
            spins += 1
            if spins > 2000:  # a few microseconds of spinning, then sleep
                _call_usleep(sleep, 10)
    _atomic_store(ctrl, 0, _IDLE)
    return here


_LIBC = ctypes.CDLL(None)
_USLEEP = ctypes.cast(_LIBC.usleep, ctypes.c_void_p).value
_THREADS: weakref.WeakSet = weakref.WeakSet()


@atexit.register
def _stop_threads() -> None:
    for scene in list(_THREADS):
        scene.stop_thread()


def library_path() -> str:
    """The Embree shared library of the ``embreex`` wheel (raises PacketCasterUnavailable)."""
    try:
        import embreex
    except ImportError as e:  # pragma: no cover - embreex is a dependency
        raise PacketCasterUnavailable(f"embreex is not installed ({e})") from e
    site = os.path.dirname(os.path.dirname(os.path.abspath(embreex.__file__)))
    found = sorted(glob.glob(os.path.join(site, "embreex.libs", "libembree4*.so*")))
    found += sorted(glob.glob(os.path.join(os.path.dirname(embreex.__file__), "libembree4*")))
    if not found:
        raise PacketCasterUnavailable(f"no libembree4 next to embreex in {site}")
    return found[0]


_LIB: ctypes.CDLL | None = None
_LIB_LOCK = threading.Lock()


def _library() -> ctypes.CDLL:
    global _LIB
    with _LIB_LOCK:
        if _LIB is None:
            path = library_path()
            try:
                lib = ctypes.CDLL(path)
            except OSError as e:
                raise PacketCasterUnavailable(f"cannot load {path}: {e}") from e
            vp, u32 = ctypes.c_void_p, ctypes.c_uint
            sigs = {
                "rtcNewDevice": (vp, [ctypes.c_char_p]),
                "rtcReleaseDevice": (None, [vp]),
                "rtcGetDeviceError": (ctypes.c_int, [vp]),
                "rtcGetDeviceProperty": (ctypes.c_ssize_t, [vp, ctypes.c_int]),
                "rtcNewScene": (vp, [vp]),
                "rtcSetSceneFlags": (None, [vp, ctypes.c_int]),
                "rtcCommitScene": (None, [vp]),
                "rtcReleaseScene": (None, [vp]),
                "rtcNewGeometry": (vp, [vp, ctypes.c_int]),
                "rtcSetNewGeometryBuffer": (
                    vp,
                    [vp, ctypes.c_int, u32, ctypes.c_int, ctypes.c_size_t, ctypes.c_size_t],
                ),
                "rtcCommitGeometry": (None, [vp]),
                "rtcAttachGeometry": (u32, [vp, vp]),
                "rtcReleaseGeometry": (None, [vp]),
                f"rtcIntersect{PACKET}": (None, [vp, vp, vp, vp]),
            }
            for name, (res, args) in sigs.items():
                fn = getattr(lib, name, None)
                if fn is None:
                    raise PacketCasterUnavailable(f"{path} has no {name}")
                fn.restype, fn.argtypes = res, args
            _LIB = lib
        return _LIB


class PacketScene:
    """The world's triangles in an Embree scene of their own, cast in packets.

    Build with ``PacketScene.build(vertices, triangles)``; ``cast(o, d, out, i0, i1)`` casts
    rays ``i0:i1`` (``out`` holds each ray's initial tfar and receives its result). Any number
    of threads may cast at once (each gets its own packet memory)."""

    def __init__(self, lib, device, scene, n_triangles: int) -> None:
        self._lib = lib
        self._device = device
        self._scene = scene
        self.n_triangles = n_triangles
        self._fn = ctypes.cast(getattr(lib, f"rtcIntersect{PACKET}"), ctypes.c_void_p).value
        self._local = threading.local()
        self._ctrl = np.zeros(_CTRL_WORDS, dtype=np.int64)
        self._thread: threading.Thread | None = None
        self._thread_buf: PacketBuffer | None = None
        self._posted: tuple | None = None  # the posted frame's arrays, kept alive
        v = int(lib.rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_VERSION))
        self.version = f"{v // 10000}.{v // 100 % 100}.{v % 100}"

    @classmethod
    def build(cls, vertices: np.ndarray, triangles: np.ndarray) -> PacketScene:
        """The scene of ``embreex``'s ``EmbreeScene`` + ``TriangleMesh`` over the same arrays
        (vertices (V, 3) float32, triangles (T, 3) int32); raises PacketCasterUnavailable."""
        lib = _library()
        v = np.ascontiguousarray(vertices, dtype=np.float32)
        t = np.ascontiguousarray(triangles, dtype=np.uint32)
        if v.ndim != 2 or v.shape[1] != 3 or t.ndim != 2 or t.shape[1] != 3:
            raise ValueError("vertices and triangles must be (N, 3)")
        device = lib.rtcNewDevice(None)
        if not device:
            raise PacketCasterUnavailable("rtcNewDevice failed (unsupported CPU?)")
        scene = None
        try:
            scene = lib.rtcNewScene(device)
            lib.rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST)
            geom = lib.rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE)
            if not geom:
                raise PacketCasterUnavailable(_error(lib, device, "rtcNewGeometry"))
            vb = lib.rtcSetNewGeometryBuffer(
                geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 16, max(len(v), 1)
            )
            ib = lib.rtcSetNewGeometryBuffer(
                geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, max(len(t), 1)
            )
            if not vb or not ib:
                raise PacketCasterUnavailable(_error(lib, device, "rtcSetNewGeometryBuffer"))
            v4 = np.zeros((len(v), 4), dtype=np.float32)  # stride 16, as embreex writes them
            v4[:, :3] = v
            ctypes.memmove(vb, v4.ctypes.data, v4.nbytes)
            ctypes.memmove(ib, t.ctypes.data, t.nbytes)
            lib.rtcCommitGeometry(geom)
            lib.rtcAttachGeometry(scene, geom)
            lib.rtcReleaseGeometry(geom)
            lib.rtcCommitScene(scene)
            err = lib.rtcGetDeviceError(device)
            if err != 0:
                raise PacketCasterUnavailable(_error(lib, device, "scene commit", err))
        except BaseException:
            if scene:
                lib.rtcReleaseScene(scene)
            lib.rtcReleaseDevice(device)
            raise
        return cls(lib, device, scene, len(t))

    def buffer(self) -> PacketBuffer:
        """This thread's packet memory (made on first use)."""
        b = getattr(self._local, "buf", None)
        if b is None:
            b = self._local.buf = new_buffer()
        return b

    def cast(self, o: np.ndarray, d: np.ndarray, out: np.ndarray, i0: int, i1: int) -> None:
        """Rays ``i0:i1`` of ``o``, ``d`` ((N, 3) float32, C order): ``out`` (N,) float32
        holds their initial tfar and receives the distance to the first hit (unchanged when
        none is nearer). Releases the GIL while casting."""
        if self._scene is None:
            raise RuntimeError("PacketScene is closed")
        b = self.buffer()
        _cast_packets(
            self._fn,
            self._scene,
            b.valid_addr,
            b.rayhit_addr,
            b.args_addr,
            b.valid,
            b.f32,
            b.u32,
            o,
            d,
            out,
            int(i0),
            int(i1),
        )

    # ------------------------------------------------------------------ the caster thread
    def start(self, o: np.ndarray, d: np.ndarray, out: np.ndarray) -> None:
        """Post the whole batch to the caster thread (started on first use) and return at
        once; ``finish()`` returns when it is cast. The arrays must not change until then;
        one batch at a time."""
        if self._scene is None:
            raise RuntimeError("PacketScene is closed")
        if self._posted is not None:
            raise RuntimeError("start: the previous batch is not finished")
        for a, shape in ((o, (len(out), 3)), (d, (len(out), 3)), (out, (len(out),))):
            if a.dtype != np.float32 or a.shape != shape or not a.flags.c_contiguous:
                raise ValueError("start: float32 C-ordered (N, 3), (N, 3) and (N,) arrays")
        if self._thread is None:
            b = self._thread_buf = new_buffer()
            self._thread = threading.Thread(
                target=_caster_thread,
                args=(self._fn, self._scene, b.valid_addr, b.rayhit_addr, b.args_addr,
                      b.valid, b.f32, b.u32, self._ctrl, _USLEEP, POLL_US),
                name="noeflight-packet-caster",
                daemon=True,
            )  # fmt: skip
            self._thread.start()
            _THREADS.add(self)
        self._posted = (o, d, out)
        _post(self._ctrl, o.ctypes.data, d.ctypes.data, out.ctypes.data, len(out))

    def finish(self) -> bool:
        """Wait for the batch of ``start`` (casting it here if the thread has not begun
        it). True when it was cast here."""
        if self._posted is None:
            raise RuntimeError("finish: nothing started")
        b = self.buffer()
        here = _claim_or_wait(
            self._fn, self._scene, b.valid_addr, b.rayhit_addr, b.args_addr,
            b.valid, b.f32, b.u32, self._ctrl, _USLEEP,
        )  # fmt: skip
        self._posted = None
        return bool(here)

    def stop_thread(self) -> None:
        """Stop the caster thread (a batch started is finished first)."""
        if self._posted is not None:
            self.finish()
        if self._thread is not None:
            _atomic_store_py(self._ctrl, _STOP)
            self._thread.join()
            self._thread = None

    def close(self) -> None:
        """Release the scene and the device (no cast may run)."""
        self.stop_thread()
        if self._scene is not None:
            self._lib.rtcReleaseScene(self._scene)
            self._lib.rtcReleaseDevice(self._device)
            self._scene = None

    def __del__(self) -> None:  # pragma: no cover - finaliser
        try:
            self.close()
        except Exception:
            pass


@njit(nogil=True, cache=True)
def _atomic_store_py(ctrl, value):
    _atomic_store(ctrl, 0, value)


def _error(lib, device, what: str, code: int | None = None) -> str:
    code = lib.rtcGetDeviceError(device) if code is None else code
    return f"{what}: Embree error {code}"
