#!/usr/bin/env python3
"""Flag functions defined at namespace scope in headers without inline, constexpr, consteval or template.

A header-only library must not define a plain function at namespace scope: two TUs that include the
header each emit a strong symbol, and the link fails (or, worse, silently picks one). This is the
check xsimd runs as test/check_inline_specifier.sh, written as a small scanner.

    python3 scripts/check_inline.py [DIR_OR_FILE ...]     # default: include/ (detail/ included)
    python3 scripts/check_inline.py --self-test           # the scanner's own cases

How it works: comments, string/char literals and preprocessor lines are blanked; then braces are
tracked with a scope stack (namespace / class / function body / other). At namespace scope, each
`{` is classified from the text since the previous `;`, `}` or `{` (the statement head):
  class-like     head starts (after template<...>, [[attributes]], SCREAMING_MACRO(...)) with
                 class/struct/union/enum: its body is skipped (member functions are implicitly inline);
  initializer    head has a top-level `=` (variables, lambdas, concepts): skipped;
  function       head has a top-level `(`: it must say inline, constexpr, consteval or
                 PARALLAX_INLINE, or start with `template <non-empty>`. An explicit specialisation
                 (`template <>`) is not implicitly inline, so it must say inline too.
Limits (a heuristic, not a parser): macros that expand to a definition are not seen; both arms of
an #if are scanned as if both were compiled, so unbalanced braces across #if arms confuse it; a
statement-like macro call without a trailing `;` that is not SCREAMING_CASE is read as part of the
next head; `inline` hidden behind a macro other than PARALLAX_INLINE is not recognised; namespace-scope
variables (which need `inline` too unless const/constexpr) are not checked.
Exit status 1 when something is flagged; the last line is "check_inline: N files, M problems".
"""
import argparse
import os
import re
import sys

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
INLINE_WORDS = re.compile(r"\b(inline|constexpr|consteval|PARALLAX_INLINE)\b")


def blank(src: str) -> str:
    """Comments, literals and preprocessor lines become spaces; newlines are kept for line numbers."""
    out = []
    i, n = 0, len(src)
    at_line_start = True
    while i < n:
        c = src[i]
        if at_line_start and c in " \t":
            out.append(c)
            i += 1
            continue
        if at_line_start and c == "#":
            # Preprocessor directive, with backslash continuations.
            while i < n and src[i] != "\n":
                if src[i] == "\\" and i + 1 < n and src[i + 1] == "\n":
                    out.append(" \n")
                    i += 2
                    continue
                out.append(" ")
                i += 1
            continue
        at_line_start = False
        if src.startswith("//", i):
            while i < n and src[i] != "\n":
                out.append(" ")
                i += 1
            continue
        if src.startswith("/*", i):
            j = src.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", src[i:j]))
            i = j
            continue
        m = re.match(r'(?:u8|u|U|L)?R"([^()\\ ]{0,16})\(', src[i:i + 24])
        if m and (i == 0 or not (src[i - 1].isalnum() or src[i - 1] == "_")):
            end = src.find(")" + m.group(1) + '"', i + m.end())
            end = n if end < 0 else end + len(m.group(1)) + 2
            out.append('"' + re.sub(r"[^\n]", " ", src[i + 1:end - 1]) + '"')
            i = end
            continue
        if c in "\"'":
            # A digit separator (1'000'000) is not a char literal.
            if c == "'" and i > 0 and src[i - 1].isalnum() and i + 1 < n and src[i + 1].isalnum():
                out.append(" ")
                i += 1
                continue
            j = i + 1
            while j < n and src[j] != c and src[j] != "\n":
                j += 2 if src[j] == "\\" else 1
            out.append(c + " " * (min(j, n) - i - 1) + (c if j < n else ""))
            i = j + 1
            continue
        if c == "\n":
            at_line_start = True
        out.append(c)
        i += 1
    return "".join(out)


def strip_balanced(s: str, open_c: str, close_c: str, start: int) -> int:
    """Index just past the bracket group that opens at s[start]."""
    depth = 0
    for k in range(start, len(s)):
        if s[k] == open_c:
            depth += 1
        elif s[k] == close_c:
            depth -= 1
            if depth == 0:
                return k + 1
    return len(s)


def strip_prefixes(head: str):
    """Remove leading template<...> lists, [[attributes]], SCREAMING_MACRO(...) calls. Returns (rest, templates)."""
    templates = []
    s = head.strip()
    while True:
        m = re.match(r"template\s*<", s)
        if m:
            end = strip_balanced(s, "<", ">", m.end() - 1)
            templates.append(s[m.end():end - 1].strip())
            s = s[end:].strip()
            r = re.match(r"requires\b", s)
            if r:  # a requires-clause before the declaration: skip one primary expression
                s = s[r.end():].strip()
                if s.startswith("("):
                    s = s[strip_balanced(s, "(", ")", 0):].strip()
                else:
                    m2 = re.match(r"[\w:]+\s*(<)?", s)
                    if m2:
                        s = s[m2.end() - 1:] if m2.group(1) else s[m2.end():]
                        if s.startswith("<"):
                            s = s[strip_balanced(s, "<", ">", 0):]
                        s = s.strip()
            continue
        if s.startswith("[["):
            s = s[strip_balanced(s, "[", "]", 0):].strip()
            continue
        m = re.match(r"[A-Z_][A-Z0-9_]*\s*\(", s)
        if m and not s.startswith("PARALLAX_INLINE"):
            s = s[strip_balanced(s, "(", ")", m.end() - 1):].strip()
            continue
        m = re.match(r"export\b", s)
        if m:
            s = s[m.end():].strip()
            continue
        return s, templates


def top_level(s: str, pred) -> int:
    """Index of the first char at paren/bracket depth 0 for which pred(s, i) is true, else -1."""
    depth = 0
    for k, c in enumerate(s):
        if c in "([":
            if depth == 0 and pred(s, k):
                return k
            depth += 1
        elif c in ")]":
            depth -= 1
        elif depth == 0 and pred(s, k):
            return k
    return -1


def is_assign(s: str, k: int) -> bool:
    if s[k] != "=":
        return False
    prev = s[k - 1] if k > 0 else ""
    nxt = s[k + 1] if k + 1 < len(s) else ""
    if nxt == "=" or prev in "=!<>+-*/%&|^":
        return False
    return not re.search(r"\boperator\s*$", s[:k])


def ends_with_requires_expression(h: str) -> bool:
    """True if h ends with `requires` or `requires (params)`: the `{` that follows opens a requires-expression."""
    s = h.rstrip()
    if s.endswith(")"):
        depth = 0
        for k in range(len(s) - 1, -1, -1):
            depth += s[k] == ")"
            depth -= s[k] == "("
            if depth == 0:
                s = s[:k].rstrip()
                break
    return re.search(r"\brequires$", s) is not None


def classify(head: str):
    """Returns ('namespace'|'class'|'function'|'other', problem-or-None, name)."""
    h = head.strip()
    if ends_with_requires_expression(h):
        return "other", None, ""
    if re.match(r"(inline\s+)?namespace\b", h) or re.fullmatch(r'extern\s*"[^"]*"', h):
        return "namespace", None, ""
    rest, templates = strip_prefixes(h)
    if re.match(r"(class|struct|union|enum)\b", rest) or re.match(r"typedef\s+(struct|union|enum)\b", rest):
        return "class", None, ""
    if top_level(rest, is_assign) >= 0:
        return "other", None, ""
    paren = top_level(rest, lambda s, k: s[k] == "(")
    if paren < 0:
        return "other", None, ""
    before = rest[:paren]
    m = re.search(r"(operator\s*(?:\(\)|[^\s(]+)|[~\w:]+(?:<[^()]*>)?)\s*$", before)
    name = re.sub(r"\s+", " ", m.group(1)) if m else "?"
    if templates and templates[0] != "":
        return "function", None, name
    if INLINE_WORDS.search(before) or INLINE_WORDS.search(h[: len(h) - len(rest)]):
        return "function", None, name
    why = "an explicit specialisation (template <>) is not implicitly inline" if templates else \
        "not inline, constexpr or a template"
    return "function", why, name


def scan(text: str):
    """Yields (line, name, why) for each offending definition."""
    src = blank(text)
    stack = []  # scope kinds
    head = 0
    paren = 0
    for i, c in enumerate(src):
        at_ns = all(k == "namespace" for k in stack)
        if at_ns:
            if c in "([":
                paren += 1
            elif c in ")]":
                paren -= 1
            elif c == ";" and paren == 0:
                head = i + 1
        if c == "{":
            if at_ns and paren == 0:
                kind, why, name = classify(src[head:i])
                if why:
                    line = src.count("\n", 0, i) + 1
                    yield line, name, why
                stack.append(kind)
                if kind == "namespace":
                    head = i + 1
            else:
                stack.append("other")
        elif c == "}":
            kind = stack.pop() if stack else "namespace"
            if all(k == "namespace" for k in stack) and kind in ("namespace", "function"):
                head = i + 1


SELF_TEST = [
    ("void f() {}", ["f"]),
    ("inline void f() {}", []),
    ("constexpr int f() { return 1; }", []),
    ("template <class T> void f(T) {}", []),
    ("template <> void f<int>(int) {}", ["f<int>"]),
    ("template <> inline void f<int>(int) {}", []),
    ("namespace a { namespace b { int g(int x = 1) { return x; } } }", ["g"]),
    ("namespace a::b { struct S { void m() {} int n() const { return 1; } }; }", []),
    ("struct S { void m(); }; void S::m() {}", ["S::m"]),
    ("struct S { void m(); }; inline void S::m() {}", []),
    ("template <class T> struct S { void m(); }; template <class T> void S<T>::m() {}", []),
    ("inline auto f = [](int x) { return x; };", []),
    ("template <class L> concept C = requires(L l) { l.f(); } && requires { typename L::t; };", []),
    ("[[nodiscard]] inline int f() { return 0; }", []),
    ("[[nodiscard]] int f() { return 0; }", ["f"]),
    ("enum class E : int { a, b }; int arr[] = {1, 2};", []),
    ("bool operator==(A, B) { return true; }", ["operator=="]),
    ("inline bool operator==(A, B) { return true; }", []),
    ("// void f() {}\n/* void g() {} */ const char* s = \"void h() {\";", []),
    ("#define X(a) void a() {}\nstatic int helper() { return 1; }", ["helper"]),
    ("template <class T> requires C<T> void f(T) {}", []),
    ("template <class W> requires requires(W w) { w(1); } void f(W&&) {}", []),
    ("template <class W> requires requires { typename W::t; } void f(W&&) {} void g() {}", ["g"]),
    ('extern "C" { void c_api() {} }', ["c_api"]),
    ("struct S {} s; void after() {}", ["after"]),
    ("PARALLAX_INLINE float fast(float x) { return x; }", []),
    ("class Foo final : public Base<int> { public: Foo() {} };", []),
    ("namespace { void anon() {} }", ["anon"]),
]


def self_test() -> int:
    bad = 0
    for code, want in SELF_TEST:
        got = [name for _, name, _ in scan(code)]
        if got != want:
            bad += 1
            print(f"self-test FAIL: {code!r}: flagged {got}, expected {want}")
    print(f"check_inline self-test: {len(SELF_TEST) - bad} passed, {bad} failed")
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="*")
    ap.add_argument("--self-test", action="store_true")
    args = ap.parse_args()
    if args.self_test:
        return self_test()
    paths = args.paths or [os.path.join(ROOT, "include")]
    files = []
    for p in paths:
        if os.path.isdir(p):
            for dirpath, _, filenames in os.walk(p):
                files += [os.path.join(dirpath, f) for f in filenames if f.endswith((".hpp", ".h"))]
        else:
            files.append(p)
    problems = 0
    for f in sorted(files):
        with open(f, encoding="utf-8") as fh:
            for line, name, why in scan(fh.read()):
                problems += 1
                print(f"{os.path.relpath(f, ROOT)}:{line}: `{name}` is defined at namespace scope but {why}; "
                      "mark it inline (or constexpr / make it a template)")
    print(f"check_inline: {len(files)} files, {problems} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
