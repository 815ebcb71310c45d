"""The little of an ELF file the embedded tools read: load segments, symbols, section sizes."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ElfFile", "ElfSizes", "read_elf"]

_SHT_SYMTAB, _SHT_NOBITS = 2, 8
_SHF_WRITE, _SHF_ALLOC = 0x1, 0x2
_PT_LOAD = 1
_STT_NOTYPE, _STT_OBJECT, _STT_FUNC = 0, 1, 2


@dataclass(frozen=True)
class ElfSizes:
    """Section sizes the way ``size`` (Berkeley format) adds them, bytes.

    Attributes
    ----------
    text : int
        Allocated read-only sections: code, constants (``.rodata``), vector table.
    data : int
        Allocated writable sections with contents (``.data``: in RAM, its initial values
        in flash).
    bss : int
        Allocated sections without contents (``.bss``: zeroed RAM).
    """

    text: int
    data: int
    bss: int

    @property
    def flash(self) -> int:
        """Flash: ``text + data`` bytes."""
        return self.text + self.data

    @property
    def static_ram(self) -> int:
        """RAM without the stack: ``data + bss`` bytes."""
        return self.data + self.bss


@dataclass(frozen=True)
class ElfFile:
    """A little-endian ELF32 or ELF64 file.

    Attributes
    ----------
    path : Path
    segments : tuple of (int, int, bytes)
        Loadable segments: (virtual address, physical (load) address, file contents).
    symbols : dict of str to (int, int)
        Name -> (address, size) of functions, objects and linker symbols; the Thumb bit of
        function addresses is cleared.
    sizes : ElfSizes
    """

    path: Path
    segments: tuple[tuple[int, int, bytes], ...]
    symbols: dict[str, tuple[int, int]]
    sizes: ElfSizes

    def address(self, name: str) -> int:
        """The address of symbol ``name``.

        Raises
        ------
        KeyError
            No such symbol (the message names the file).
        """
        try:
            return self.symbols[name][0]
        except KeyError:
            raise KeyError(f"symbol {name!r} not found in {self.path}") from None


def read_elf(path: str | Path) -> ElfFile:
    """Read the segments, symbols and section sizes of a little-endian ELF file.

    Raises
    ------
    ValueError
        The file is not a little-endian ELF32/ELF64 file.
    """
    p = Path(path)
    d = p.read_bytes()
    if d[:4] != b"\x7fELF" or d[5] != 1 or d[4] not in (1, 2):
        raise ValueError(f"Parameter path: {p} is not a little-endian ELF file")
    wide = d[4] == 2
    if wide:
        phoff, shoff = struct.unpack_from("<QQ", d, 32)
        phentsize, phnum, shentsize, shnum = struct.unpack_from("<HHHH", d, 54)
        ph_fmt, sh_fmt, sym_fmt, sym_size = "<IIQQQQQQ", "<IIQQQQIIQQ", "<IBBHQQ", 24
    else:
        phoff, shoff = struct.unpack_from("<II", d, 28)
        phentsize, phnum, shentsize, shnum = struct.unpack_from("<HHHH", d, 42)
        ph_fmt, sh_fmt, sym_fmt, sym_size = "<IIIIIIII", "<IIIIIIIIII", "<IIIBBH", 16
    segments = []
    for k in range(phnum):
        ph = struct.unpack_from(ph_fmt, d, phoff + k * phentsize)
        if wide:
            p_type, _, off, vaddr, paddr, filesz = ph[:6]
        else:
            p_type, off, vaddr, paddr, filesz = ph[:5]
        if p_type == _PT_LOAD and filesz:
            segments.append((vaddr, paddr, d[off:off + filesz]))
    sections = [struct.unpack_from(sh_fmt, d, shoff + k * shentsize) for k in range(shnum)]
    text = data = bss = 0
    symbols: dict[str, tuple[int, int]] = {}
    for sh in sections:
        _, sh_type, flags, _, offset, size, link = sh[:7]
        if flags & _SHF_ALLOC:
            if sh_type == _SHT_NOBITS:
                bss += size
            elif flags & _SHF_WRITE:
                data += size
            else:
                text += size
        if sh_type == _SHT_SYMTAB:
            strtab = sections[link][4]
            for j in range(size // sym_size):
                fields = struct.unpack_from(sym_fmt, d, offset + j * sym_size)
                if wide:
                    name, info, _, _, value, sym_sz = fields
                else:
                    name, value, sym_sz, info, _, _ = fields
                kind = info & 0xF
                if name == 0 or kind not in (_STT_NOTYPE, _STT_OBJECT, _STT_FUNC):
                    continue
                o = strtab + name
                nm = d[o:d.index(b"\0", o)].decode("ascii", "replace")
                if kind == _STT_FUNC:
                    value &= ~1  # the Thumb bit
                symbols.setdefault(nm, (value, sym_sz))
    return ElfFile(p, tuple(segments), symbols, ElfSizes(text, data, bss))
