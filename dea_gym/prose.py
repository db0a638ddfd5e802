"""Find result numbers typed by hand into the README and the documentation pages.

A page may state a *result* (something a run of this code measured or computed) only inside a
generated block (``<!-- generated: NAME (python -m dea_gym.publish) -->`` ... ``<!-- end: NAME -->``),
which ``python -m dea_gym.publish`` rebuilds from ``results/`` and the code: a hand-typed result
goes stale when the next run changes it. :func:`stray_numbers` reads every page's prose (outside
generated blocks, fenced code, inline code, link targets and HTML comments) and reports each result
number with its page, line and the number as written.

**What is a result number.** A number is one when what it is written with says so:

- *ratios*: a number followed by ``×`` or ``x`` (``0.25×``, ``6-8x``), or a number after ``x`` that
  is not round (``x1.72``);
- *rates*: steps per second (``34,619 steps/s``, ``2.46 M env-steps/s``);
- *rank correlations*: a number shortly after ``τ``, ``tau`` or ``Kendall``;
- *counts of outcomes*: ``N of M`` (``6 of 6 tasks``, ``40 of 105 validations``) and a number
  before ``failures``, ``failed``, ``breakdowns`` or ``terminations``;
- *wall clocks*: ``N min M s``;
- *measured quantities*: a number with a unit that a measurement yields but a definition can also
  carry: µm (an error or a displacement), ``%``, a duration (µs, ms, s, min); and a number that is
  a whole cell of a hand-typed Markdown table (its unit is in the header).

The first five are results whatever their value. A measured quantity is a *definition*, and may
stay in prose, when it is

1. **round**: one significant digit (``1 ms`` control period, ``0.5 s``, ``60 µm`` jump, ``+30 %``
   mass): a chosen value is round, a measured one almost never is;
2. **a tolerance**, written with ``±`` (``±15 %`` band);
3. **a source's own number**, in a sentence that names the source: the paper's numbers
   (:data:`dea_gym.reproduce.ROWS` and the paper's 0-110 µm range) where the sentence names the
   paper, and the data sheets' (every number of ``dea_gym/data/hardware.json``, and its lengths in
   µm) where it names a data sheet.

:data:`ALLOWED` is the short list of phrases that are definitions although the rule reads them as
results (each with its reason); :data:`EXEMPT_PAGES` the pages that are not checked: the changelog,
a record of what earlier versions measured (each figure belongs to the change of its entry, so no
later run makes it stale), and the hardware sources, quotes of data sheets (no figure on it is an
output of this code).

The rule cannot tell a rounded measurement ("about 2 minutes") from a chosen value: a round result
passes. Everything else a run measures is caught, so a page that quotes a leaderboard figure, a
wall clock or a speed by hand fails ``tests/test_publish.py``.
"""

from __future__ import annotations

import bisect
import itertools
import json
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

PAGES = ("README.md", "docs/*.md")
"""The pages checked (as :data:`dea_gym.publish.PAGES`)."""

EXEMPT_PAGES = frozenset({"docs/changelog.md", "docs/hardware_sources.md"})
"""Pages not checked: the changelog (history: the measurements of earlier versions, each of the
change its entry describes) and the hardware sources (quotes of data sheets, each with its source)."""

ALLOWED: dict[str, str] = {
    r"95 % (?:\w+ )?(?:interval|bootstrap|confidence)": "a confidence level is the statistic's definition "
    "(dea_gym.benchmark.seed_stats.CONFIDENCE)",
    r"0\.25 % of the final value": "the settling time's definition (dea_gym.experiments.SETTLING_AMPLITUDE)",
}
"""Phrases (regular expressions) whose numbers are definitions although the rule reads them as
results, each with its reason."""

_BEGIN = re.compile(r"<!-- generated: (?P<name>[\w-]+) \(python -m dea_gym\.publish\) -->")
_FENCE = re.compile(r"^\s*(?P<fence>```|~~~)")
_NUM = r"(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?:e[-+]?\d+)?"
_SEP = r"\s*(?:–|—|-|to|…)\s*"
_VALUE = rf"(?P<value>{_NUM}(?:{_SEP}{_NUM})*)"
_START = r"(?<![\w.,/@#=^-])"
_END = r"(?![\w.]*\d)"
_MEASURED_UNIT = r"\s?(?:[µμ]m|um)(?![/\w])|\s?%|\s?(?:[µμ]s|us|ms|s|min|minutes?|seconds?)(?![\w/])"
_KINDS: tuple[tuple[str, re.Pattern[str], bool], ...] = tuple(
    (kind, re.compile(pattern), always)
    for kind, pattern, always in (
        ("ratio", rf"{_START}{_VALUE}\s?[×x](?![\w\d]|\s*\d)", True),
        ("ratio", rf"(?<![\w])[x×](?P<value>{_NUM}){_END}", False),
        ("rate", rf"{_START}{_VALUE}\s?(?:[kM]\s?)?(?:env-)?steps(?:/s| per second)", True),
        ("rank correlation", rf"(?:τ|\btau\b|Kendall)[^\d\n|]{{0,40}}?{_START}{_VALUE}{_END}", True),
        ("count", rf"(?<!seed ){_START}(?P<value>{_NUM}) of (?:\S+ ){{0,2}}?(?P<total>{_NUM})(?![\w.]*\d|\s?%)", True),
        ("count", rf"{_START}(?P<value>{_NUM})\s+(?:\w+\s+)?(?:failures|failed|breakdowns|terminations)\b", True),
        ("duration", rf"{_START}(?P<value>{_NUM}\s?min\s{_NUM})\s?s\b", True),
        ("measured", rf"(?P<sign>[±+−]?){_START}{_VALUE}(?:{_MEASURED_UNIT})", False),
    )
)
_CELL = re.compile(rf"^\s*[±+−]?{_VALUE}\s*(?:[µμ]m|um|%|×|x|[µμ]s|ms|s)?\s*$")
_SENTENCE = re.compile(r"(?:[^.!?]|[.!?](?!\s+[A-Z]))+")
"""A sentence: up to a full stop, question or exclamation mark that a capital follows."""
_PAPER = re.compile(r"\bpaper|Gu et al|Gu, Gupta", re.I)
_DATASHEET = re.compile(r"data ?sheet|manual", re.I)


@dataclass(frozen=True)
class Finding:
    """A result number outside a generated block: where it is, as written, and what kind it is."""

    page: str
    line: int
    number: str
    kind: str

    def __str__(self) -> str:
        return f"{self.page}:{self.line}: {self.number!r} ({self.kind}) is typed by hand outside a generated block"


def _numbers(value: str) -> list[str]:
    return re.findall(_NUM, value)


def is_round(number: str) -> bool:
    """Whether ``number`` (as written) has at most one significant digit (``0.5``, ``60``, ``1,000``)."""
    mantissa = re.split(r"e", number.replace(",", ""))[0]
    return len(mantissa.replace(".", "").strip("0")) <= 1


@cache
def paper_numbers() -> frozenset[float]:
    """The numbers the paper publishes: its table's (:data:`dea_gym.reproduce.ROWS`) and the full
    range of its references, µm (:data:`dea_gym.tasks.training.RANGE`)."""
    from dea_gym.reproduce import ROWS
    from dea_gym.tasks.training import RANGE

    return frozenset({float(r.paper) for r in ROWS} | {round(RANGE[1] * 1e6, 9)})


@cache
def datasheet_numbers() -> frozenset[float]:
    """The data sheets' numbers: every number in ``dea_gym/data/hardware.json`` (values and the
    quotes of their sources), and its values in metres also in µm."""
    path = Path(__file__).parent / "data" / "hardware.json"
    text = path.read_text()
    found = {float(n.replace(",", "")) for n in re.findall(_NUM, text)}
    for entry in json.loads(text).values():
        if isinstance(entry, dict) and entry.get("unit") == "m" and isinstance(entry.get("value"), float):
            found.add(entry["value"] * 1e6)
    return frozenset(found)


def _quoted(number: str, sentence: str) -> bool:
    """Whether ``number`` is the paper's or a data sheet's, in a sentence that names that source."""
    value = float(number.replace(",", ""))
    digits = len(number.split(".")[1]) if "." in number else 0

    def among(known: frozenset[float]) -> bool:
        return any(abs(round(k, digits) - value) <= 1e-9 * max(1.0, abs(value)) for k in known)

    return bool(
        (_PAPER.search(sentence) and among(paper_numbers()))
        or (_DATASHEET.search(sentence) and among(datasheet_numbers()))
    )


def prose(text: str) -> list[tuple[int, str]]:
    """The prose lines of a Markdown page, numbered from 1: outside generated blocks and fenced code,
    with inline code, link targets, URLs, HTML comments and tags replaced by a space (a line that is
    not prose is given as empty, so paragraphs stay apart)."""
    lines, block, fence = [], None, None
    for number, line in enumerate(text.splitlines(), 1):
        if block is not None:
            if line.strip() == f"<!-- end: {block} -->":
                block = None
            lines.append((number, ""))
            continue
        if fence is not None:
            match = _FENCE.match(line)
            fence = None if match and match["fence"] == fence else fence
            lines.append((number, ""))
            continue
        if begin := _BEGIN.search(line):
            block = begin["name"]
            lines.append((number, ""))
            continue
        if match := _FENCE.match(line):
            fence = match["fence"]
            lines.append((number, ""))
            continue
        line = re.sub(r"(`+).+?\1", " ", line)
        line = re.sub(r"\]\([^)]*\)", "]", line)
        line = re.sub(r"<!--.*?-->|<[^>]+>|https?://\S+", " ", line)
        lines.append((number, line))
    if block is not None:
        raise ValueError(f"the generated block {block!r} has no '<!-- end: {block} -->' line")
    return lines


def _paragraphs(lines: list[tuple[int, str]]) -> list[list[tuple[int, str]]]:
    """Consecutive prose lines; a heading, a list item and a table row each start a new one."""
    paragraphs: list[list[tuple[int, str]]] = [[]]
    for number, line in lines:
        if not line.strip():
            paragraphs.append([])
            continue
        after_row = bool(paragraphs[-1]) and paragraphs[-1][-1][1].lstrip().startswith("|")
        if re.match(r"\s*(?:#|[-*+] |\d+\. |\|)", line) or after_row:
            paragraphs.append([])
        paragraphs[-1].append((number, line))
    return [p for p in paragraphs if p]


def _table_cells(line: str) -> list[str]:
    """The cells of a Markdown table row; none for its separator row."""
    if not line.lstrip().startswith("|") or re.fullmatch(r"[\s|:-]+", line):
        return []
    return line.strip().strip("|").split("|")


def _scan(paragraph: list[tuple[int, str]], page: str) -> list[Finding]:
    """The result numbers of one paragraph (its numbered prose lines) of ``page``."""
    joined = "\n".join(line for _, line in paragraph)
    starts = list(itertools.accumulate((len(line) + 1 for _, line in paragraph), initial=0))
    sentences = [m.span() for m in _SENTENCE.finditer(joined)]

    def line_of(position: int) -> int:
        return paragraph[bisect.bisect_right(starts, position) - 1][0]

    def definitional(match: re.Match[str]) -> bool:
        if match.groupdict().get("sign") == "±":
            return True
        start = match.start("value")
        sentence = next((joined[a:b] for a, b in sentences if a <= start < b), joined)
        return all(is_round(n) or _quoted(n, sentence) for n in _numbers(match["value"]))

    findings = []
    taken = [m.span() for pattern in ALLOWED for m in re.finditer(pattern, joined)]  # a number is reported once
    for kind, pattern, always in _KINDS:
        for match in pattern.finditer(joined):
            if any(a <= match.start("value") < b for a, b in taken) or (not always and definitional(match)):
                continue
            taken.append(match.span())
            written = match["value"] if kind == "rank correlation" else match.group(0).strip()
            findings.append(Finding(page, line_of(match.start("value")), written, kind))
    reported = {f.line for f in findings}
    for number, line in paragraph:
        cells = [] if number in reported else [_CELL.match(cell) for cell in _table_cells(line)]
        bare = [m for m in cells if m and not all(is_round(n) for n in _numbers(m["value"]))]
        if bare:
            findings.append(Finding(page, number, bare[0].group(0).strip(), "table cell"))
    return findings


def find_result_numbers(text: str, page: str = "<page>") -> list[Finding]:
    """Every result number of ``text`` (a Markdown page called ``page``) outside a generated block,
    by the rule of this module's docstring."""
    try:
        lines = prose(text)
    except ValueError as e:
        raise ValueError(f"{page}: {e}") from None
    findings = [f for paragraph in _paragraphs(lines) for f in _scan(paragraph, page)]
    return sorted(set(findings), key=lambda f: (f.page, f.line, f.number))


def stray_numbers(root: Path) -> list[Finding]:
    """The result numbers typed by hand into the pages of the checkout at ``root`` (its README and
    ``docs/*.md``, but :data:`EXEMPT_PAGES`)."""
    findings: list[Finding] = []
    for path in sorted({p for pattern in PAGES for p in root.glob(pattern)}):
        page = path.relative_to(root).as_posix()
        if page not in EXEMPT_PAGES:
            findings += find_result_numbers(path.read_text(), page)
    return findings
