"""The keyframes of a compiled DynaBARN obstacle plugin (``easylibobs_N.so``), read from its machine code.

The 60 released DynaBARN worlds (``Daffan/the-barn-challenge`` ``jackal_helper/worlds/DynaBARN``)
ship their obstacles only as compiled Gazebo model plugins (``jackal_helper/plugins/*.so``, x86-64
ELF); the C++ sources DynaBARN's generator writes (``aninair1905/DynaBARN``
``create_plugin_polynomial.py:8-59``) are not released. Each plugin's ``Load`` makes one
``PoseAnimation(name, length, loop)`` and, per keyframe, ``CreateKeyFrame(t)`` and
``Translation(Vector3d(x, y, 0))``, with every number a literal. The plugins are built without
optimisation, so ``Load`` passes each number through ``%xmm0`` or ``%rax`` and a stack slot right
before the call that takes it. :func:`read_plugin_binary` decodes ``Load`` instruction by
instruction (only the forms such code uses; anything else is refused), follows those moves, and
names each call by the dynamic symbol its PLT entry jumps through. Nothing is executed.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass, field

from lfhcp_data.errors import InputError

FIX = "give the compiled plugins the-barn-challenge ships (jackal_helper/plugins), or their keyframes as JSON or CSV"
_LOAD = re.compile(r"_ZN6gazebo\d+\w+?4LoadEN5boost10shared_ptrINS_7physics5ModelEEE")
_CALLS = {
    "_ZN6gazebo6common13PoseAnimationC1E": "animation",
    "_ZN6gazebo6common13PoseAnimation14CreateKeyFrameEd": "keyframe",
    "_ZN8ignition4math2v47Vector3IdEC1ERKd": "vector",
    "_ZN6gazebo6common12PoseKeyFrame11TranslationERKN8ignition4math2v47Vector3IdEE": "translation",
}


@dataclass(frozen=True)
class PluginAnimation:
    """A plugin's animation: name (as its file stem gives it), length (s), loop, keyframes (M, 3)
    [t (s), x (m), y (m)], and the file it came from."""

    name: str
    length: float
    loop: bool
    keyframes: tuple[tuple[float, float, float], ...]
    file: str


@dataclass
class _Elf:
    data: bytes
    sections: list[tuple[str, int, int, int, int, int, int]]  # name, type, addr, offset, size, link, entsize

    def section(self, name: str) -> tuple[str, int, int, int, int, int, int] | None:
        return next((s for s in self.sections if s[0] == name), None)

    def at(self, address: int, size: int) -> bytes:
        """``size`` bytes at a virtual address of a section held in the file."""
        for _, kind, addr, offset, length, _, _ in self.sections:
            if kind != 8 and addr and addr <= address and address + size <= addr + length:  # 8: NOBITS
                return self.data[offset + address - addr : offset + address - addr + size]
        raise ValueError(f"address {address:#x} is in no section of the file")


def _elf(data: bytes) -> _Elf:
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1 or struct.unpack_from("<H", data, 18)[0] != 62:
        raise ValueError("not a 64-bit little-endian x86-64 ELF file")
    (shoff,) = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    raw = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
    names = raw[shstrndx][4]
    sections = [(_cstring(data, names + r[0]), r[1], r[3], r[4], r[5], r[6], r[9]) for r in raw]
    return _Elf(data, sections)


def _cstring(data: bytes, offset: int) -> str:
    return data[offset : data.index(b"\0", offset)].decode("ascii", "replace")


def _symbols(elf: _Elf, index: int) -> list[tuple[str, int, int]]:
    """(name, value, size) of the symbol table in section ``index``."""
    _, _, _, offset, size, link, _ = elf.sections[index]
    strings = elf.sections[link][3]
    out = []
    for k in range(size // 24):
        name, _, _, _, value, length = struct.unpack_from("<IBBHQQ", elf.data, offset + 24 * k)
        out.append((_cstring(elf.data, strings + name), value, length))
    return out


def _plt_names(elf: _Elf) -> dict[int, str]:
    """Address of each PLT stub -> the symbol whose GOT slot it jumps through."""
    by_slot: dict[int, str] = {}
    for _, kind, _, offset, size, link, _ in elf.sections:
        if kind != 4:  # SHT_RELA
            continue
        symbols = _symbols(elf, link)
        for k in range(size // 24):
            slot, info = struct.unpack_from("<QQ", elf.data, offset + 24 * k)
            if info >> 32:
                by_slot[slot] = symbols[info >> 32][0]
    stubs: dict[int, str] = {}
    for name in (".plt", ".plt.sec", ".plt.got"):
        found = elf.section(name)
        if found is None:
            continue
        _, _, addr, offset, size, _, entsize = found
        stride = entsize or 16
        for start in range(0, size - stride + 1, stride):
            stub = elf.data[offset + start : offset + start + stride]
            jump = stub.find(b"\xff\x25")
            if jump >= 0 and jump + 6 <= len(stub):
                slot = addr + start + jump + 6 + struct.unpack_from("<i", stub, jump + 2)[0]
                if slot in by_slot:
                    stubs[addr + start] = by_slot[slot]
    return stubs


@dataclass
class _State:
    """What ``Load`` has put where, as far as the animation goes."""

    xmm0: float | None = None
    rax: int | None = None  # raw 8 bytes loaded from a constant
    registers: dict[int, int] = field(
        default_factory=dict
    )  # register number -> an rbp offset (lea) or an immediate
    slots: dict[int, float] = field(default_factory=dict)  # rbp offset -> double stored there
    length: float | None = None
    loop: bool | None = None
    times: list[float] = field(default_factory=list)
    points: list[tuple[float, float] | None] = field(default_factory=list)
    vector: tuple[float, float] | None = None


def read_plugin_binary(data: bytes, file: str) -> PluginAnimation:
    """The animation a compiled DynaBARN plugin's ``Load`` builds (see the module notes), or an
    InputError naming ``file`` when it is not such a plugin."""
    try:
        elf = _elf(data)
        symbols = [s for i, sec in enumerate(elf.sections) if sec[1] in (2, 11) for s in _symbols(elf, i)]
        loads = {(value, size) for name, value, size in symbols if _LOAD.match(name) and size}
        if len(loads) != 1:
            raise ValueError(f"{len(loads)} functions gazebo::*::Load(physics::ModelPtr, ...), not one")
        ((start, size),) = loads
        state = _run(elf, start, elf.at(start, size), _plt_names(elf))
    except (ValueError, IndexError, struct.error) as exc:
        raise InputError(
            file, "Load", f"not a DynaBARN obstacle plugin this reader knows ({exc})", FIX
        ) from None
    if state.length is None or state.loop is None:
        raise InputError(
            file, "PoseAnimation", "no PoseAnimation(name, length, loop) with a literal length", FIX
        )
    if not state.times or any(p is None for p in state.points):
        raise InputError(file, "CreateKeyFrame", "no keyframes, or one without a literal translation", FIX)
    frames = tuple((t, p[0], p[1]) for t, p in zip(state.times, state.points) if p is not None)
    stem = file.rsplit("/", 1)[-1].removesuffix(".so")
    return PluginAnimation(stem, state.length, state.loop, frames, file)


def _run(elf: _Elf, start: int, code: bytes, calls: dict[int, str]) -> _State:
    """Decode ``code`` (at virtual address ``start``) and follow the moves of the animation's numbers."""
    state = _State()
    at = 0
    while at < len(code):
        length, effect = _decode(code, at)
        address = start + at
        _apply(effect, state, elf, address + length, calls)
        at += length
    return state


def _double(raw: bytes) -> float:
    return float(struct.unpack("<d", raw)[0])


def _apply(effect: tuple, state: _State, elf: _Elf, next_address: int, calls: dict[int, str]) -> None:
    kind = effect[0]
    if kind == "load_rip_xmm0":  # movsd disp(%rip),%xmm0
        state.xmm0 = _double(elf.at(next_address + effect[1], 8))
    elif kind == "load_rip_rax":  # mov disp(%rip),%rax
        state.rax = int.from_bytes(elf.at(next_address + effect[1], 8), "little")
    elif kind == "store_rax":  # mov %rax,disp(%rbp)
        if state.rax is not None:
            state.slots[effect[1]] = _double(state.rax.to_bytes(8, "little"))
    elif kind == "zero_xmm0":  # pxor %xmm0,%xmm0
        state.xmm0 = 0.0
    elif kind == "store_xmm0":  # movsd %xmm0,disp(%rbp)
        if state.xmm0 is not None:
            state.slots[effect[1]] = state.xmm0
    elif kind == "load_slot_xmm0":  # movsd disp(%rbp),%xmm0
        state.xmm0 = state.slots.get(effect[1])
    elif kind == "clobber_xmm0":
        state.xmm0 = None
    elif kind == "clobber_rax":
        state.rax = None
    elif kind in ("lea_rbp", "mov_imm"):  # lea disp(%rbp),%reg; mov $imm,%reg
        state.registers[effect[2]] = effect[1]
        state.rax = None if effect[2] == 0 else state.rax
    elif kind == "call":
        name = calls.get(next_address + effect[1], "")
        role = next((r for prefix, r in _CALLS.items() if name.startswith(prefix)), None)
        if role == "animation":
            state.length, state.loop = state.xmm0, bool(state.registers.get(2))  # %edx: the bool
        elif role == "keyframe":
            if state.xmm0 is None:
                raise ValueError("a keyframe time that is not a literal")
            state.times.append(state.xmm0)
            state.points.append(None)
        elif role == "vector":  # Vector3d(x, y, z): references to stack slots in %rsi, %rdx
            rsi, rdx = state.registers.get(6), state.registers.get(2)
            x = None if rsi is None else state.slots.get(rsi)
            y = None if rdx is None else state.slots.get(rdx)
            state.vector = None if x is None or y is None else (x, y)
        elif role == "translation":
            if not state.points or state.points[-1] is not None or state.vector is None:
                raise ValueError("a translation that follows no keyframe, or not a literal vector")
            state.points[-1] = state.vector
        state.xmm0, state.rax, state.registers = None, None, {}  # what a call may clobber


_PREFIXES = {0x66, 0xF2, 0xF3, 0x64, 0x65, 0x2E, 0x3E, 0x26, 0x36}


def _decode(code: bytes, at: int) -> tuple[int, tuple]:
    """The length of the instruction at ``at`` and its effect on the animation's numbers."""
    i, prefixes, rex = at, set(), 0
    while code[i] in _PREFIXES:
        prefixes.add(code[i])
        i += 1
    if 0x40 <= code[i] <= 0x4F:
        rex = code[i]
        i += 1
    op = code[i]
    i += 1
    if op == 0x0F:
        op2 = code[i]
        i += 1
        if 0x80 <= op2 <= 0x8F:  # jcc rel32
            return i + 4 - at, ("other",)
        if op2 in (0x05, 0x0B, 0xA2):  # syscall, ud2, cpuid
            return i - at, ("other",)
        if op2 in _TWO_BYTE_MODRM:
            length, mod, reg, rm, disp = _modrm(code, i)
            end = i + length
            reg |= 8 if rex & 4 else 0
            if op2 == 0x10 and 0xF2 in prefixes and reg == 0:
                if mod == 0 and rm == 5:
                    return end - at, ("load_rip_xmm0", disp)
                if rm == 5 and mod in (1, 2):
                    return end - at, ("load_slot_xmm0", disp)
            if op2 == 0x11 and 0xF2 in prefixes and reg == 0 and rm == 5 and mod in (1, 2):
                return end - at, ("store_xmm0", disp)
            if op2 == 0xEF and 0x66 in prefixes and mod == 3 and reg == 0 and rm == 0:
                return end - at, ("zero_xmm0",)
            if op2 in (0x10, 0x28, 0x6E, 0x7E, 0xD6, 0x57, 0xEF) and reg == 0:
                return end - at, ("clobber_xmm0",)
            return end - at, ("other",)
        raise ValueError(f"an instruction 0f {op2:02x} this reader does not decode")
    if op in _ONE_BYTE_MODRM or op in (0x80, 0x81, 0x83, 0xC6, 0xC7, 0x69, 0x6B, 0xF6, 0xF7, 0xC0, 0xC1):
        length, mod, reg, rm, disp = _modrm(code, i)
        end = i + length
        if op in (0x80, 0x83, 0xC6, 0x6B, 0xC0, 0xC1) or (op == 0xF6 and reg == 0):
            end += 1
        elif op in (0x81, 0xC7, 0x69) or (op == 0xF7 and reg == 0):
            end += 2 if 0x66 in prefixes else 4
        full_reg = reg | (8 if rex & 4 else 0)
        if rex & 8 and op == 0x8B and mod == 0 and rm == 5 and full_reg == 0:
            return end - at, ("load_rip_rax", disp)
        if rex & 8 and op == 0x89 and full_reg == 0 and rm == 5 and mod in (1, 2) and not rex & 1:
            return end - at, ("store_rax", disp)
        if rex & 8 and op == 0x8D and rm == 5 and mod in (1, 2) and not rex & 1:
            return end - at, ("lea_rbp", disp, full_reg)
        writes_reg = op in (0x8B, 0x8D, 0x63, 0x03, 0x0B, 0x13, 0x1B, 0x23, 0x2B, 0x33, 0x69, 0x6B)
        writes_rm = mod == 3 and op not in (0x38, 0x39, 0x3A, 0x3B, 0x84, 0x85)
        if (writes_reg and full_reg == 0) or (writes_rm and rm == 0 and not rex & 1):
            return end - at, ("clobber_rax",)
        return end - at, ("other",)
    if 0x50 <= op <= 0x5F or op in (0x90, 0xC3, 0xC9, 0xCC, 0x98, 0x99, 0xF4):
        return i - at, ("other",)
    if 0xB8 <= op <= 0xBF:
        size = 8 if rex & 8 else 4
        value = int.from_bytes(code[i : i + size], "little")
        return i + size - at, ("mov_imm", value, (op - 0xB8) | (8 if rex & 1 else 0))
    if op in (0xE8, 0xE9):
        rel = struct.unpack_from("<i", code, i)[0]
        return i + 4 - at, ("call", rel) if op == 0xE8 else ("other",)
    if op == 0xEB or 0x70 <= op <= 0x7F:
        return i + 1 - at, ("other",)
    if op <= 0x3D and op & 7 in (4, 5):  # op al/eax, imm
        return i + (1 if op & 7 == 4 else 4) - at, ("other",)
    raise ValueError(f"an instruction {op:02x} this reader does not decode")


_ONE_BYTE_MODRM = {
    *(b + k for b in range(0x00, 0x40, 8) for k in range(4)),
    0x63,
    0x84,
    0x85,
    0x86,
    0x87,
    0x88,
    0x89,
    0x8A,
    0x8B,
    0x8D,
    0xD1,
    0xD3,
    0xFE,
    0xFF,
}
_TWO_BYTE_MODRM = {
    0x10,
    0x11,
    0x12,
    0x13,
    0x14,
    0x16,
    0x17,
    0x1E,
    0x1F,
    0x28,
    0x29,
    0x2A,
    0x2C,
    0x2D,
    0x2E,
    0x2F,
    *range(0x40, 0x50),
    0x51,
    0x54,
    0x57,
    0x58,
    0x59,
    0x5A,
    0x5C,
    0x5E,
    0x6E,
    0x6F,
    0x7E,
    0x7F,
    *range(0x90, 0xA0),
    0xAF,
    0xB6,
    0xB7,
    0xBE,
    0xBF,
    0xD6,
    0xEF,
}


def _modrm(code: bytes, i: int) -> tuple[int, int, int, int, int]:
    """Length of a ModRM operand at ``i`` (with SIB and displacement), and its mod, reg, rm and displacement."""
    modrm = code[i]
    mod, reg, rm = modrm >> 6, (modrm >> 3) & 7, modrm & 7
    length, disp = 1, 0
    if mod != 3 and rm == 4:
        base = code[i + 1] & 7
        length += 1
        if mod == 0 and base == 5:
            disp = struct.unpack_from("<i", code, i + length)[0]
            length += 4
    if mod == 0 and rm == 5:
        disp = struct.unpack_from("<i", code, i + length)[0]
        length += 4
    elif mod == 1:
        disp = struct.unpack_from("<b", code, i + length)[0]
        length += 1
    elif mod == 2:
        disp = struct.unpack_from("<i", code, i + length)[0]
        length += 4
    return length, mod, reg, rm, disp
