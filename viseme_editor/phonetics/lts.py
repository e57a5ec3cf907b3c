"""Letter-to-sound rules for words the CMU dictionary lacks (our own rules, written from English spelling).

``letters_to_phonemes("baldy") -> ("B", "AO1", "L", "D", "IY0")``

How it works
------------
A left-to-right scan over the lower-cased letters. At each position the rules for the current letter
are tried in order; a rule is ``(left context, letters, right context, phonemes)`` and the first whose
letters match here and whose contexts match the text on either side wins and consumes its letters.
Contexts are regular expressions over letters with four shorthands:

    #   the word boundary            V   a vowel letter  [aeiouy]
    C   a consonant letter           E   a front vowel   [eiy]   (soft c and g)
    M   (right context only) "magic e": one consonant, then e at the end of the word or before a
        suffix (s, d, r, ly, ful, less, ness, ment), which makes the vowel before it long (name, baked)

Doubled consonants sound once. Vowels come out without stress except the ones a rule marks as
reduced (AH0, IH0, ER0); stress is then assigned: primary on the syllable before -tion/-sion/-ic/-ity
/-ial/-ian/-ious, on the last syllable for -ee/-eer/-ese/-ette/-oon/-ique, otherwise on the first
full vowel; long vowels elsewhere get secondary stress unless they end the word, the rest are
unstressed (short a/o/u vowels after the primary reduce to AH0). Every result has exactly one
primary stress and only valid ARPAbet labels.

These rules get roughly a third of unseen dictionary words exactly right and most phonemes right
(the test measures it); they exist so that a name or a made-up word still gets a plausible mouth
shape, with a warning that tells the user which word was guessed.
"""

from __future__ import annotations

import re
from functools import lru_cache

from viseme_editor.phonetics.arpabet import DIPHTHONGS, VOWELS, is_valid

__all__ = ["letters_to_phonemes"]

_MACROS = {
    "V": "[aeiouy]",
    "C": "[bcdfghjklmnpqrstvwxz]",
    "E": "[eiy]",
    "M": r"(?:th|ch|[bcdfgklmnpstvz])e(?:s|d|r|rs|ly|ful|less|ness|ment)?$",
}

# (left, letters, right, phonemes). "" context = anything; "-" phonemes = silent.
# Ordered: longer and more specific patterns first within each letter.
_RULES_TEXT = r"""
a | augh |      | AO
a | au   |      | AO
a | aw   |      | AO
a | ai   | r    | EH
a | ai   |      | EY
a | ay   |      | EY
a | alk  |      | AO K
a | all  |      | AO L
a | al   | [tds] | AO L
a | alm  |      | AA M
w | ar   | C|#  | AO R
a | are  | #    | EH R
a | ar   | E    | EH R
a | ar   |      | AA R
w | a    | [^rckgxy]  | AA
qu | a   | [^rckgxy]  | AA
a | a    | nge  | EY
a | a    | ste# | EY
a | a    | tion | EY
a | a    | M    | EY
a | a    | #    | AH0
a | a    |      | AE

b | b    |      | B

c | chr  |      | K R
c | chl  |      | K L
c | ch   |      | CH
c | ck   |      | K
c | cc   | E    | K S
V | ci   | [aou] | SH
c | c    | E    | S
c | c    |      | K

d | dges | #    | JH IH0 Z
d | dge  |      | JH
V.*([pkfsx]|ch|sh)e | d | # | T
d | d    |      | D

e | eau  |      | OW
e | eigh |      | EY
c | ei   |      | IY
e | ei   |      | EY
e | eer  |      | IH R
e | ear  | C    | ER
e | ear  |      | IH R
e | ee   |      | IY
e | ea   |      | IY
[fvpbmkh] | ew |  | Y UW
e | ew   |      | UW
e | eu   |      | UW
e | ey   | #    | IY
e | ey   |      | EY
e | err  |      | EH R
e | ere  | #    | IH R
e | er   |      | ER0
V.* | e | # | -
e | e    | #    | IY
V.*[td] | e | d# | IH0
V.*C | e | d#   | -
V.*(s|z|x|ch|sh|g|c) | e | s# | IH0
V.*C | e | s#   | -
e | e    | [ao] | IY
e | e    | M    | IY
e | e    |      | EH

f | f    |      | F

g | gh   | #    | G
# | gh   |      | G
g | gh   |      | -
# | gn   |      | N
g | gu   | [ei] | G
g | g    | E    | JH
g | g    |      | G

h | h    | V    | HH
h | h    |      | -

i | igh  |      | AY
i | ign  | #    | AY N
V.*C | ie | s?# | IY
i | ie   | [dsr]?# | AY
i | ie   | C    | IY
i | ire  | #    | AY ER0
i | ir   | [^aeiouy]|# | ER
i | i    | (nd|ld)# | AY
i | i    | M    | AY
i | i    | [aeou] | IY
i | i    | #    | IY
i | i    |      | IH

j | j    |      | JH

# | kn   |      | N
k | k    |      | K

C | l    | e#   | AH0 L
C | l    | es#  | AH0 L
C | l    | ed#  | AH0 L
l | l    |      | L

m | mb   | #    | M
m | m    |      | M

n | nge  | (d|s)?# | N JH
n | ngi  |      | N JH
n | ngy  |      | N JH
n | ng   |      | NG
n | nk   |      | NG K
n | n    |      | N

o | ough |      | AO
o | ould |      | UH D
o | oor  |      | AO R
o | ook  |      | UH K
o | oo   |      | UW
o | oa   |      | OW
o | oe   | #    | OW
o | oi   |      | OY
o | oy   |      | OY
o | our  |      | AW ER0
o | ou   |      | AW
o | ow   | [nl] | AW
o | ow   |      | OW
w | or   |      | ER
o | ore  | #    | AO R
o | or   |      | AO R
o | old  |      | OW L D
o | o    | ng   | AO
o | o    | ff   | AO
o | o    | M    | OW
o | o    | #    | OW
[aeiouy].*[^aeiouy] | o | n# | AH0
o | o    |      | AA

p | ph   |      | F
# | ps   |      | S
# | pn   |      | N
p | p    |      | P

q | que  | #    | K
q | qu   |      | K W
q | q    |      | K

r | rh   |      | R
r | r    |      | R

s | sch  |      | S K
s | sh   |      | SH
s | sc   | E    | S
V | sion |      | ZH AH0 N
s | sion |      | SH AH0 N
V | sure |      | ZH ER0
s | sure |      | SH ER0
V | s    | V    | Z
([bdgmnlrvwy]|[bdgmnlrvzsxc]e|[iaeou]e|[cs]he) | s | # | Z
s | s    |      | S

t | tch  |      | CH
t | tion |      | SH AH0 N
t | tial |      | SH AH0 L
t | tious |     | SH AH0 S
t | ture |      | CH ER0
t | th   |      | TH
t | t    |      | T

u | ue   | #    | UW
u | ui   |      | UW
u | ure  | #    | Y UH R
u | ur   |      | ER
[pbf] | u | (ll|sh) | UH
([rlj]|ch|s) | u | M | UW
u | u    | M    | Y UW
u | u    | [aeio] | UW
u | u    | #    | UW
u | u    |      | AH

v | v    |      | V

# | wr   |      | R
w | wh   |      | W
w | w    |      | W

# | x    |      | Z
x | xion |      | K SH AH0 N
x | x    |      | K S

# | y    | V    | Y
[aeiou] | y | V | Y
[aeiouy].*[^aeiouy] | y | # | IY
y | y    | #    | AY
y | y    | M    | AY
y | y    | V    | Y
y | y    |      | IH

z | z    |      | Z
"""


def _compile_context(text: str, side: str) -> re.Pattern[str] | None:
    text = text.strip()
    if not text:
        return None
    out = []
    for ch in text:
        if ch == "#":
            out.append("^" if side == "left" else "$")
        elif ch in _MACROS:
            out.append(_MACROS[ch])
        else:
            out.append(ch)
    body = "".join(out)
    return re.compile(f"(?:{body})$" if side == "left" else f"(?:{body})")


def _parse_rules():
    rules: dict[str, list[tuple[re.Pattern | None, str, re.Pattern | None, tuple[str, ...]]]] = {}
    for line in _RULES_TEXT.strip().splitlines():
        if not line.strip():
            continue
        left, letters, right, phones = (part.strip() for part in line.split(" | "))
        # A left context that is just the rule's own first letter is a label for readability.
        left_re = None if left == letters[0] else _compile_context(left, "left")
        right_re = _compile_context(right, "right")
        ph = () if phones == "-" else tuple(phones.split())
        for p in ph:
            assert is_valid(p), (line, p)
        rules.setdefault(letters[0], []).append((left_re, letters, right_re, ph))
    return rules


_RULES = _parse_rules()
_CONSONANT_LETTERS = set("bcdfghjklmnpqrstvwxz")

_STRESS_BEFORE = ("tion", "sion", "cian", "tial", "cial", "ical", "ic", "ity", "ial", "ian", "ious", "eous", "ient")
_STRESS_FINAL = ("ee", "eer", "ese", "ette", "oon", "ique", "esque", "eur")
_REDUCE_AFTER_PRIMARY = {"AE": "AH", "AA": "AH", "AH": "AH", "UH": "AH", "IH": "IH"}


def _scan(word: str) -> list[tuple[str, int]]:
    """Phonemes (without stress unless a rule gives it) with the index of the letter each came from."""
    out: list[tuple[str, int]] = []
    i = 0
    n = len(word)
    while i < n:
        ch = word[i]
        # Doubled consonants sound once (but "cc" before e/i/y is K S, handled by the c rules).
        if ch in _CONSONANT_LETTERS and i + 1 < n and word[i + 1] == ch and not (ch == "c" and word[i + 2: i + 3] in ("e", "i", "y")):
            i += 1
            continue
        for left_re, letters, right_re, phones in _RULES.get(ch, ()):
            if not word.startswith(letters, i):
                continue
            if left_re is not None and not left_re.search(word[:i]):
                continue
            if right_re is not None and not right_re.match(word[i + len(letters):]):
                continue
            out.extend((p, i) for p in phones)
            i += len(letters)
            break
        else:  # no rule: a letter we do not know (should not happen for a-z)
            i += 1
    return out


def _assign_stress(word: str, scanned: list[tuple[str, int]]) -> list[str]:
    phones = [p for p, _ in scanned]
    free = [k for k, p in enumerate(phones) if p in VOWELS]  # no digit yet
    reduced = [k for k, p in enumerate(phones) if p[:-1] in VOWELS and p[-1].isdigit()]
    if not free and not reduced:
        return phones
    primary = None
    if free:
        primary = free[0]
        for suffix in _STRESS_FINAL:
            if word.endswith(suffix) and len(free) > 1:
                primary = free[-1]
                break
        else:
            for suffix in _STRESS_BEFORE:
                if word.endswith(suffix):
                    cut = len(word) - len(suffix)
                    before = [k for k in free if scanned[k][1] < cut]
                    if before:
                        primary = before[-1]
                    break
    else:
        primary = reduced[0]
    last_vowel = max(free + reduced)
    result = []
    for k, p in enumerate(phones):
        if k == primary:
            result.append((p[:-1] if p[-1].isdigit() else p) + "1")
        elif p in VOWELS:
            if p in DIPHTHONGS and k != last_vowel:
                result.append(p + "2")
            elif k > primary and p in _REDUCE_AFTER_PRIMARY:
                result.append(_REDUCE_AFTER_PRIMARY[p] + "0")
            else:
                result.append(p + "0")
        else:
            result.append(p)
    return result


@lru_cache(maxsize=4096)
def letters_to_phonemes(word: str) -> tuple[str, ...]:
    """ARPAbet (with stress digits) for a word from its spelling alone; () if it has no letters."""
    letters = re.sub(r"[^a-z]", "", word.lower())
    if not letters:
        return ()
    phones = _assign_stress(letters, _scan(letters))
    if not any(p[:-1] in VOWELS for p in phones):
        # Only consonant letters ("hmm", "brr", "pst"): give it a vowel so it can be said.
        phones = ["AH1"] + phones if phones else ["AH1"]
    # Collapse a phoneme repeated across a letter boundary ("k" + "c" -> K K).
    collapsed: list[str] = []
    for p in phones:
        if collapsed and collapsed[-1] == p and p not in VOWELS and not p[-1].isdigit():
            continue
        collapsed.append(p)
    return tuple(collapsed)
