"""What a deck may make LIGGGHTS do: only the commands packcli's own templates use, with the
arguments they use them with. Checked before every run, whoever wrote the deck.

LIGGGHTS can run shell commands (``shell``), Python, read and write any file (``include``,
``log``, ``dump``, ``print ... file``, ``processors ... file``), and run commands from inside
others (``if ... then "..."``, ``run N every M "..."``). A run folder is data a user may have
been sent, so its deck is read as such: every line, and every command quoted inside an ``if``,
must be on the allow-list below, files are plain names inside the run folder, variables only of
the styles the templates use (``loop``, ``equal``: numbers, never strings from the environment
or a file), and no line may be continued (``&``) or be built from a variable (``$x shell``).
"""

from __future__ import annotations

import re

from ..errors import InputError, excerpt

# every command packcli's templates use (tests/test_deck_check.py checks both ways: every rendered
# deck passes, and every command here appears in some rendered deck)
COMMANDS = {"atom_style", "atom_modify", "boundary", "newton", "communicate", "units", "processors", "region",
            "create_box", "neighbor", "neigh_modify", "fix", "unfix", "pair_style", "pair_coeff", "timestep",
            "compute", "variable", "thermo_style", "thermo", "thermo_modify", "run", "print", "if", "label", "jump",
            "next", "write_dump", "velocity", "group"}
FIX_STYLES = {"gravity", "nve/sphere", "check/timestep/gran", "wall/gran", "property/global", "mesh/surface",
              "particletemplate/sphere", "particledistribution/discrete/massbased", "insert/pack", "multisphere",
              "particletemplate/multisphere"}
COMPUTE_STYLES = {"erotate/sphere"}
REGION_STYLES = {"block", "cylinder"}
VARIABLE_STYLES = {"loop", "equal", "delete"}
# a file a deck reads or writes: a plain name in the run folder
FILE_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")
_NUMBER = re.compile(r"^[0-9]+$")


class DeckRefused(InputError):
    """A deck with a command (or an argument) outside what packcli's templates render."""


def words(line: str, *, where: str) -> list[str]:
    """Split a LIGGGHTS input line into words: quotes ('...' or "...") group, # outside quotes
    starts a comment. Quotes are kept on the words so a caller can tell a quoted command."""
    return _split(line, where)[0]


def _split(line: str, where: str) -> tuple[list[str], str]:
    """(words, the line without its comment)."""
    out, cur, quote, i = [], "", None, 0
    while i < len(line):
        c = line[i]
        if quote:
            cur += c
            if c == quote:
                quote = None
        elif c in "\"'":
            if line.startswith(c * 3, i):
                raise DeckRefused("triple quotes are not used by packcli's decks", field=where)
            quote = c
            cur += c
        elif c == "#":
            break
        elif c.isspace():
            if cur:
                out.append(cur)
                cur = ""
        else:
            cur += c
        i += 1
    if quote:
        raise DeckRefused("unbalanced quotes", field=where)
    if cur:
        out.append(cur)
    return out, line[:i]


def _unquote(word: str) -> str | None:
    if len(word) >= 2 and word[0] == word[-1] and word[0] in "\"'":
        return word[1:-1]
    return None


def _file(name: str, where: str):
    if not FILE_NAME.match(name):
        raise DeckRefused(f"file {excerpt(name)} is not a plain file name in the run folder", field=where)


def _after(ws: list[str], key: str) -> list[str]:
    return [ws[i + 1] for i, w in enumerate(ws[:-1]) if w == key]


def check_command(ws: list[str], where: str, depth: int = 0):
    cmd = ws[0]
    if "$" in cmd or cmd not in COMMANDS:
        raise DeckRefused(f"command {excerpt(cmd)} is not one packcli's decks use", field=where)
    args = ws[1:]
    if cmd == "fix":
        if len(args) < 3 or args[2] not in FIX_STYLES:
            raise DeckRefused(f"fix style {excerpt(args[2] if len(args) > 2 else '')} is not one packcli's decks use",
                              field=where)
        for name in _after(args, "file"):
            _file(name, where)
    elif cmd == "compute" and (len(args) < 3 or args[2] not in COMPUTE_STYLES):
        raise DeckRefused("compute style is not one packcli's decks use", field=where)
    elif cmd == "region" and (len(args) < 2 or args[1] not in REGION_STYLES):
        raise DeckRefused("region style is not one packcli's decks use", field=where)
    elif cmd == "variable":
        if len(args) < 2 or args[1] not in VARIABLE_STYLES:
            raise DeckRefused(f"variable style {excerpt(args[1] if len(args) > 1 else '')} is not one packcli's "
                              "decks use (loop, equal)", field=where)
    elif cmd == "group":
        if len(args) < 3 or args[1] != "type" or not all(_NUMBER.match(a) for a in args[2:]):
            raise DeckRefused("group takes atom types only here (group ID type 1 2 ...)", field=where)
    elif cmd == "run":
        if len(args) != 1 or not _NUMBER.match(args[0]):
            raise DeckRefused("run takes one step count here (no every/pre/post commands)", field=where)
    elif cmd == "processors":
        if not all(_NUMBER.match(a) or a == "*" for a in args):
            raise DeckRefused("processors takes only the grid here", field=where)
    elif cmd == "jump":
        if len(args) != 2 or args[0] != "SELF":
            raise DeckRefused("jump goes to a label of the same deck only (jump SELF label)", field=where)
    elif cmd == "neighbor" and (len(args) != 2 or args[1] != "bin"):
        # LIGGGHTS 3.8 runs "multi" beside pair gran, but its lists then hold no neighbours: the
        # spheres pass through each other and only the walls hold them (measured, docs/dem.md)
        raise DeckRefused("neighbor takes a skin and bin here (multi finds no granular contacts in LIGGGHTS 3.8)",
                          field=where)
    elif cmd == "pair_style" and (not args or args[0] != "gran"):
        raise DeckRefused("pair_style is gran in packcli's decks", field=where)
    elif cmd == "pair_coeff" and args != ["*", "*"]:
        raise DeckRefused("pair_coeff takes * * only (gran reads no coefficient file)", field=where)
    elif cmd == "print":
        if not args or _unquote(args[0]) is None:
            raise DeckRefused("print takes one quoted text", field=where)
        rest = args[1:]
        if rest and not (len(rest) == 2 and rest[0] in ("file", "append")):
            raise DeckRefused("print takes one quoted text and at most a file", field=where)
        for name in rest[1:]:
            _file(name, where)
    elif cmd == "write_dump":
        if len(args) < 3:
            raise DeckRefused("write_dump needs a group, a style and a file", field=where)
        _file(args[2], where)
    elif cmd == "if":
        _check_if(args, where, depth)


def _check_if(args: list[str], where: str, depth: int):
    """``if "cond" then "cmd" ... [elif "cond" "cmd" ...] [else "cmd" ...]``: every quoted command
    is checked like a line of its own."""
    if depth > 2:
        raise DeckRefused("if nested too deeply", field=where)
    if len(args) < 3 or args[1] != "then":
        raise DeckRefused("if takes a condition, then, and quoted commands", field=where)
    i = 2
    while i < len(args):
        word = args[i]
        if word == "elif":
            i += 2  # the condition: an expression, not a command
            continue
        if word == "else":
            i += 1
            continue
        inner = _unquote(word)
        if inner is None:
            raise DeckRefused("if runs only quoted commands", field=where)
        ws = words(inner, where=where)
        if ws:
            check_command(ws, where, depth + 1)
        i += 1


def check_deck(text: str, *, file: str = "in.deck"):
    """Raise :class:`DeckRefused` naming the line unless every command of ``text`` is allowed."""
    for n, line in enumerate(text.split("\n"), start=1):
        # LIGGGHTS splits lines only at \n and words at any whitespace: a \r or \f could hide a
        # second command from a line-by-line reading, so the deck is printable ASCII, tabs, \n
        bad = next((c for c in line if not (" " <= c <= "~" or c == "\t")), None)
        if bad is not None:
            raise DeckRefused(f"character {bad!r} is not in packcli's decks (printable ASCII only)", file=file,
                              field=f"line {n}")
    for n, line in enumerate(text.split("\n"), start=1):
        where = f"line {n}"
        try:
            ws, code = _split(line, where)
            if code.rstrip().endswith("&"):
                raise DeckRefused("continued lines (&) are not used by packcli's decks", field=where)
            if ws:
                check_command(ws, where)
        except DeckRefused as exc:
            raise DeckRefused(exc.detail, file=file, field=where) from None
