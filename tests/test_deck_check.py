"""The deck's command check: every deck packcli renders passes it, every command on the allow-list
is one packcli's decks use, and what a hostile deck could make LIGGGHTS do is refused line by line."""

import pytest

from packcli.dem.deck_check import COMMANDS, DeckRefused, check_deck, words


def _rendered_decks():
    """The golden set: both cases, every experiment, the baseline, the case's model files and
    every effect at its probe (tests/golden_decks.py)."""
    from golden_decks import decks

    for data in decks().values():
        yield data.decode()


def test_every_rendered_deck_passes_and_uses_every_allowed_command():
    used = set()
    n = 0
    for deck in _rendered_decks():
        check_deck(deck)
        n += 1
        for line in deck.split("\n"):
            ws = words(line, where="")
            if ws:
                used.add(ws[0])
    assert n >= 70
    assert used == COMMANDS  # the allow-list is exactly what the templates use


GOOD = 'fix ins all insert/pack seed 50000017 distributiontemplate pdd maxattempt 300 region ins mass_in_region 1e-05'


@pytest.mark.parametrize("line, why", [
    ("shell touch /tmp/x", "command 'shell'"),
    ("python f input 1 v_x format f here \"import os\"", "command 'python'"),
    ("include /etc/passwd", "command 'include'"),
    ("log /tmp/evil.log", "command 'log'"),
    ("dump d all custom 1 /tmp/x id", "command 'dump'"),
    ("write_restart /tmp/x", "command 'write_restart'"),
    ("read_data /etc/shadow", "command 'read_data'"),
    ('print "x" file /tmp/evil', "is not a plain file name"),
    ('print "x" append ../evil', "is not a plain file name"),
    ('print "x" screen no universe yes', "at most a file"),
    ("write_dump all custom /tmp/fill.dump id type x y z radius", "is not a plain file name"),
    ("fix m all mesh/surface file ../../etc/passwd type 2", "is not a plain file name"),
    ("fix p all print 1 \"x\" file out.txt", "fix style 'print'"),
    ("fix a all ave/time 1 1 1 c_x file out.txt", "fix style 'ave/time'"),
    ("compute c all property/atom x", "compute style"),
    ("variable h getenv HOME", "variable style 'getenv'"),
    ("variable f file /etc/passwd", "variable style 'file'"),
    ("variable p python f", "variable style 'python'"),
    ("variable s string shell", "variable style 'string'"),
    ('if "1 > 0" then "shell touch /tmp/x"', "command 'shell'"),
    ('if "1 > 0" then "jump SELF a" else "include x"', "command 'include'"),
    ('if "1 > 0" then "if \'1 > 0\' then \'shell x\'"', "command 'shell'"),
    ('if "1 > 0" then shell', "only quoted commands"),
    ('run 10 every 5 "shell touch /tmp/x"', "one step count"),
    ("run 10 post no", "one step count"),
    ("processors 1 1 1 file /tmp/x", "only the grid"),
    ("jump /tmp/deck label", "jump SELF label"),
    ("$c touch /tmp/x", "command '$c'"),
    ("${cmd} x", "command '${cmd}'"),
    ("neighbor 4e-05 multi", "multi finds no granular contacts"),
    ("neighbor 4e-05 nsq", "neighbor takes a skin and bin"),
    ("pair_style eam", "pair_style is gran"),
    ("pair_coeff * * /etc/shadow", "pair_coeff takes * * only"),
    ("region r prism 0 1 0 1 0 1 0 0 0", "region style"),
    ("fix g all gravity 9.81 vector 0 0 -1 &", "continued lines"),
    ('print """x"""', "triple quotes"),
    ('print "unbalanced', "unbalanced quotes"),
    ("fix g all gravity 9.81\rshell touch /tmp/x", "printable ASCII"),
    ("fix g all gravity 9.81\x0bshell touch /tmp/x", "printable ASCII"),
    ("fix g all gravity 9.81\x00shell", "printable ASCII"),
    ("label é", "printable ASCII"),
])
def test_hostile_lines_are_refused_naming_the_line(line, why):
    deck = f"# a deck\n{GOOD}\n{line}\nrun 10\n"
    with pytest.raises(DeckRefused) as exc:
        check_deck(deck, file="in.deck")
    msg = str(exc.value)
    assert msg.startswith("in.deck: line 3: ") and why in msg, msg
    assert "\n" not in msg


def test_comments_and_quoted_hashes_are_not_commands():
    check_deck('# shell touch x\nprint "PACKCLI chunk # $(step)" # shell\nfix g all gravity 9.81 vector 0 0 -1\n')
