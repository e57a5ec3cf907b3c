"""Numbers written with digits, expanded to the words a speaker says (American English).

``expand_number(token)`` takes one token (already split from the text at spaces) and returns its
words, or None when the token holds no number. Handled: integers (``42``, ``1,234,567``, ``-5``),
decimals (``3.14`` -> three point one four, ``.5``), ordinals (``21st`` -> twenty first), years
(four-digit numbers from 1100 to 2099: ``1984`` -> nineteen eighty four, ``1905`` -> nineteen oh five,
``2005`` -> two thousand five, ``2024`` -> twenty twenty four), decades (``1990s``, ``80s``),
currency (``$5``, ``$5.50``, ``£3``, ``€1.20``, ``¥100``), percentages (``50%``, ``2.5%``), clock
times (``10:30``, ``3:00`` -> three o'clock) and digit/letter mixtures (``mp3`` -> mp three).
"""

from __future__ import annotations

import re

__all__ = ["cardinal", "ordinal", "year", "expand_number", "has_digit"]

_ONES = ("zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen "
         "fifteen sixteen seventeen eighteen nineteen").split()
_TENS = "_ _ twenty thirty forty fifty sixty seventy eighty ninety".split()
_SCALES = ((10 ** 12, "trillion"), (10 ** 9, "billion"), (10 ** 6, "million"), (1000, "thousand"))
_DIGIT_NAMES = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")
_MAX = 10 ** 15


def has_digit(s: str) -> bool:
    return any(c.isdigit() for c in s)


def _below_thousand(n: int) -> list[str]:
    words: list[str] = []
    hundreds, rest = divmod(n, 100)
    if hundreds:
        words += [_ONES[hundreds], "hundred"]
    if rest >= 20:
        tens, ones = divmod(rest, 10)
        words.append(_TENS[tens])
        if ones:
            words.append(_ONES[ones])
    elif rest or not words:
        words.append(_ONES[rest])
    return words


def cardinal(n: int) -> list[str]:
    """``1234 -> one thousand two hundred thirty four``; negative numbers get "minus"."""
    if n < 0:
        return ["minus"] + cardinal(-n)
    if n >= _MAX:  # read out digit by digit, as people do with long codes
        return [_DIGIT_NAMES[int(c)] for c in str(n)]
    if n < 1000:
        return _below_thousand(n)
    words: list[str] = []
    for value, name in _SCALES:
        if n >= value:
            count, n = divmod(n, value)
            words += cardinal(count) + [name]
    if n:
        words += _below_thousand(n)
    return words


_ORDINAL_IRREGULAR = {"one": "first", "two": "second", "three": "third", "five": "fifth", "eight": "eighth",
                      "nine": "ninth", "twelve": "twelfth"}


def _ordinal_word(w: str) -> str:
    if w in _ORDINAL_IRREGULAR:
        return _ORDINAL_IRREGULAR[w]
    if w.endswith("y"):
        return w[:-1] + "ieth"
    return w + "th"


def ordinal(n: int) -> list[str]:
    """``21 -> twenty first``, ``100 -> one hundredth``."""
    words = cardinal(n)
    return words[:-1] + [_ordinal_word(words[-1])]


def year(n: int) -> list[str]:
    """A year as it is read: ``1984 -> nineteen eighty four``, ``1900 -> nineteen hundred``,
    ``1905 -> nineteen oh five``, ``2000 -> two thousand``, ``2008 -> two thousand eight``."""
    if not 1000 <= n <= 9999:
        return cardinal(n)
    hi, lo = divmod(n, 100)
    if n % 1000 == 0 or (2000 <= n < 2010):
        return cardinal(n)
    if lo == 0:
        return cardinal(hi) + ["hundred"]
    if lo < 10:
        return cardinal(hi) + ["oh", _ONES[lo]]
    return cardinal(hi) + cardinal(lo)


def _plural_word(w: str) -> str:
    if w.endswith("y"):
        return w[:-1] + "ies"
    if w.endswith("x"):
        return w + "es"
    return w + "s"


def _digits(s: str) -> list[str]:
    return [_DIGIT_NAMES[int(c)] for c in s if c.isdigit()]


_CURRENCY = {
    "$": ("dollar", "dollars", "cent", "cents"),
    "£": ("pound", "pounds", "penny", "pence"),
    "€": ("euro", "euros", "cent", "cents"),
    "¥": ("yen", "yen", "", ""),
}
_NUM = r"(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?|\.\d+"
_RE_CURRENCY = re.compile(rf"^([-+]?)([$£€¥])({_NUM})$")
_RE_PERCENT = re.compile(rf"^([-+]?)({_NUM})%$")
_RE_ORDINAL = re.compile(r"^(\d{1,3}(?:,\d{3})+|\d+)(st|nd|rd|th)$", re.IGNORECASE)
_RE_DECADE = re.compile(r"^(?:'?(\d0)|(\d{2}\d0))'?s$", re.IGNORECASE)
_RE_NUMBER = re.compile(rf"^([-+]?)({_NUM})$")
_RE_TIME = re.compile(r"^(\d{1,2}):(\d{2})$")


def _is_year(s: str) -> bool:
    return len(s) == 4 and s.isdigit() and 1100 <= int(s) <= 2099


def _number_words(num: str, *, as_year: bool = True) -> list[str]:
    """An unsigned number string (commas, decimals) to words."""
    if num.startswith("."):
        num = "0" + num
    whole, _, frac = num.partition(".")
    if as_year and not frac and _is_year(whole):
        words = year(int(whole))
    else:
        words = cardinal(int(whole.replace(",", "")))
    if frac:
        words += ["point"] + _digits(frac)
    return words


def expand_number(token: str) -> list[str] | None:
    """The spoken words of one token with digits, or None if the token is not a number form."""
    t = token.strip()
    if not has_digit(t):
        return None
    m = _RE_CURRENCY.match(t)
    if m:
        sign, sym, num = m.groups()
        one, many, sub_one, sub_many = _CURRENCY[sym]
        num = "0" + num if num.startswith(".") else num
        whole, _, frac = num.partition(".")
        amount = int(whole.replace(",", ""))
        words = ["minus"] if sign == "-" else []
        if len(frac) == 2 and sub_one:  # $5.50: dollars and cents
            cents = int(frac)
            if amount:
                words += cardinal(amount) + [one if amount == 1 else many]
            if cents:
                if amount:
                    words.append("and")
                words += cardinal(cents) + [sub_one if cents == 1 else sub_many]
            if not amount and not cents:
                words += ["zero", many]
            return words
        words += _number_words(num, as_year=False)
        words.append(one if (amount == 1 and not frac) else many)
        return words
    m = _RE_PERCENT.match(t)
    if m:
        sign, num = m.groups()
        return (["minus"] if sign == "-" else []) + _number_words(num, as_year=False) + ["percent"]
    m = _RE_ORDINAL.match(t)
    if m:
        return ordinal(int(m.group(1).replace(",", "")))
    m = _RE_DECADE.match(t)
    if m:
        short, full = m.groups()
        words = year(int(full)) if full else cardinal(int(short))
        if full and len(words) >= 2 and words[-1] == "hundred":  # 1900s -> nineteen hundreds
            return words[:-1] + ["hundreds"]
        return words[:-1] + [_plural_word(words[-1])]
    m = _RE_TIME.match(t)
    if m:
        h, mins = int(m.group(1)), int(m.group(2))
        if h <= 24 and mins < 60:
            if mins == 0:
                return cardinal(h) + ["o'clock"]
            if mins < 10:
                return cardinal(h) + ["oh", _ONES[mins]]
            return cardinal(h) + cardinal(mins)
    m = _RE_NUMBER.match(t)
    if m:
        sign, num = m.groups()
        words = _number_words(num, as_year=not sign)
        if sign == "-":
            words = ["minus"] + words
        return words
    # Mixtures of digits and other characters (mp3, 4x4, 10-20, 3/4): expand each digit run.
    parts = re.findall(r"\d+(?:\.\d+)?|[^\d]+", t)
    words: list[str] = []
    for part in parts:
        if part[0].isdigit():
            words += _number_words(part, as_year=True)
        else:
            sep = {"-": "to", "/": "over", "x": "by", "+": "plus", "&": "and", "=": "equals"}.get(part.lower())
            if sep is not None and len(parts) == 3 and parts[0][0].isdigit() and parts[2][0].isdigit():
                words.append(sep)
            else:
                words.append(part)
    return words
