#!/usr/bin/env python3
"""Writes the malformed label files of this folder and expected.tsv.

Each case is (file name, bytes, expected line, a substring of the message).
tests/segmentation/malformed_input_test.cc parses every file with the
parser its extension names and checks that it fails with
"<path>:<line>: expected ..." containing the substring. Run from anywhere:
    python3 tests/data/segmentation/malformed/make_corpus.py
"""
import os

HERE = os.path.dirname(os.path.abspath(__file__))

TG_HEAD = 'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = 1\ntiers? <exists>\nsize = 1\nitem []:\n'


def textgrid(intervals, size=None, xmax=1):
    n = len(intervals) if size is None else size
    s = TG_HEAD.replace("xmax = 1", "xmax = %s" % xmax)
    s += '    item [1]:\n        class = "IntervalTier"\n        name = "phones"\n        xmin = 0\n        xmax = %s\n' % xmax
    s += "        intervals: size = %d\n" % n
    for i, (a, b, t) in enumerate(intervals, 1):
        s += "        intervals [%d]:\n            xmin = %s\n            xmax = %s\n            text = \"%s\"\n" % (i, a, b, t)
    return s

GOOD_TG = textgrid([(0, 0.5, "a"), (0.5, 1, "b")])

EAF_HEAD = '<?xml version="1.0" encoding="UTF-8"?>\n<ANNOTATION_DOCUMENT AUTHOR="" DATE="2020-01-01T00:00:00Z" FORMAT="3.0" VERSION="3.0">\n<HEADER MEDIA_FILE="" TIME_UNITS="milliseconds"/>\n'


def eaf(slots, annotations):
    s = EAF_HEAD + "<TIME_ORDER>\n"
    for sid, value in slots:
        s += '<TIME_SLOT TIME_SLOT_ID="%s"%s/>\n' % (sid, '' if value is None else ' TIME_VALUE="%s"' % value)
    s += '</TIME_ORDER>\n<TIER LINGUISTIC_TYPE_REF="lt" TIER_ID="phones">\n'
    for aid, r1, r2, v in annotations:
        s += ('<ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID="%s" TIME_SLOT_REF1="%s" TIME_SLOT_REF2="%s">'
              '<ANNOTATION_VALUE>%s</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION></ANNOTATION>\n') % (aid, r1, r2, v)
    s += "</TIER>\n</ANNOTATION_DOCUMENT>\n"
    return s

GOOD_EAF = eaf([("ts1", 0), ("ts2", 500), ("ts3", 1000)], [("a1", "ts1", "ts2", "a"), ("a2", "ts2", "ts3", "b")])

JSON_HEAD = '{"format": "facework-tiers", "format_version": 1,\n "start_s": 0, "end_s": 1,\n "tiers": [\n  {"name": "phones", "kind": "interval", "intervals": [\n'


def tiers_json(rows, tail="]}]}\n"):
    return JSON_HEAD + ",\n".join('    {"start_s": %s, "end_s": %s, "label": "%s"}' % r for r in rows) + tail

CSV_HEAD = "# facework tiers start_s=0 end_s=1\ntier,start_s,end_s,label\n"

CASES = [
    # ---- TextGrid
    ("truncated.TextGrid", GOOD_TG[: GOOD_TG.index("text = \"b\"") - 4], 22, "got end of file"),
    ("wrong_count.TextGrid", textgrid([(0, 0.5, "a"), (0.5, 1, "b")], size=3), 22, "got end of file"),
    ("overlap.TextGrid", textgrid([(0, 0.5, "a"), (0.4, 1, "b")]), 20, "overlapping intervals"),
    ("negative_duration.TextGrid", textgrid([(0, 0.5, "a"), (0.5, 0.3, "b"), (0.3, 1, "c")]), 21, "a negative duration"),
    ("huge_number.TextGrid", textgrid([(0, "1e999", "a")]), 17, "a finite number"),
    ("bad_utf8.TextGrid", textgrid([(0, 1, "caf\xe9")]).encode("latin-1"), 18, "valid UTF-8"),
    ("bad_utf16.TextGrid", b"\xff\xfe" + GOOD_TG.encode("utf-16-le") + b"x", 23, "an even number of bytes"),
    ("no_header.TextGrid", "xmin = 0\n", 1, "ooTextFile"),
    ("huge_count.TextGrid", textgrid([], size=99999999999999999999), 14, "a whole number >= 0"),
    # ---- HTK label files
    ("truncated.lab", "0 1000000 a\n1000000 20", 2, "\"<start> <end> <label>\""),
    ("overlap.lab", "0 1000000 a\n900000 2000000 b\n", 2, "overlapping labels"),
    ("negative_duration.lab", "0 1000000 a\n1000000 500000 b\n", 2, "a negative duration"),
    ("huge_number.lab", "0 99999999999999999999999 a\n", 1, "an end time in 100 ns units"),
    ("bad_utf8.lab", b"0 10 caf\xe9\n", 1, "valid UTF-8"),
    ("unterminated_quote.lab", '0 10 "abc\n', 1, "a closing \""),
    ("two_scores.lab", "0 10 a -1.5 -2.5\n", 1, "a label after a score"),
    ("mlf_header.lab", "#!MLF!#\n", 1, "read it as an MLF"),
    # ---- MLF
    ("truncated.mlf", '#!MLF!#\n"*/a.lab"\n0 10 a\n10 20 b\n', 5, 'a line "." ending the transcription'),
    ("no_header.mlf", '"*/a.lab"\n0 10 a\n.\n', 1, "#!MLF!#"),
    ("overlap.mlf", '#!MLF!#\n"*/a.lab"\n0 10 a\n5 20 b\n.\n', 4, "overlapping labels"),
    ("negative_duration.mlf", '#!MLF!#\n"*/a.lab"\n0 10 a\n10 5 b\n.\n', 4, "a negative duration"),
    ("huge_number.mlf", '#!MLF!#\n"*/a.lab"\n0 1e30 a\n.\n', 3, "a whole number"),
    ("subdirectory.mlf", '#!MLF!#\n"*" -> "/labs"\n', 2, "sub-directory definition"),
    ("duplicate.mlf", '#!MLF!#\n"*/a.lab"\n0 10 a\n.\n"*/a.lab"\n0 10 a\n.\n', 5, "each pattern once"),
    ("bad_utf16.mlf", b"\xfe\xff" + '#!MLF!#\n'.encode("utf-16-be") + b"\xdc\x00", 2, "low surrogate"),
    # ---- EAF
    ("truncated.eaf", GOOD_EAF[: GOOD_EAF.index("</TIER>")], 12, "well-formed XML"),
    ("overlap.eaf", eaf([("ts1", 0), ("ts2", 500), ("ts3", 400), ("ts4", 1000)],
                        [("a1", "ts1", "ts2", "a"), ("a2", "ts3", "ts4", "b")]), 12, "overlapping annotations"),
    ("negative_duration.eaf", eaf([("ts1", 0), ("ts2", 500), ("ts3", 300)],
                                  [("a1", "ts1", "ts2", "a"), ("a2", "ts2", "ts3", "b")]), 11, "a negative duration"),
    ("huge_number.eaf", eaf([("ts1", 0), ("ts2", 99999999999999)], [("a1", "ts1", "ts2", "a")]), 6,
     "whole number of milliseconds"),
    ("unknown_slot.eaf", eaf([("ts1", 0)], [("a1", "ts1", "ts9", "a")]), 8, "TIME_SLOT_REF2 naming a TIME_SLOT"),
    ("unaligned_at_end.eaf", eaf([("ts1", 0), ("ts2", None)], [("a1", "ts1", "ts2", "a")]), 6,
     "an aligned time slot"),
    ("bad_encoding.eaf", GOOD_EAF.replace(">a<", ">caf\xe9<").encode("latin-1"), 10, "well-formed XML"),
    ("doctype.eaf", '<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY a "aaaa">]>\n<x>&a;</x>\n', 2, "no DOCTYPE"),
    ("wrong_root.eaf", '<?xml version="1.0"?>\n<TextGrid/>\n', 2, "ANNOTATION_DOCUMENT"),
    ("frames.eaf", GOOD_EAF.replace('TIME_UNITS="milliseconds"', 'TIME_UNITS="PAL-frames"'), 3, "milliseconds"),
    # ---- CSV
    ("truncated.csv", CSV_HEAD + 'phones,0,0.5,a\nphones,0.5,1,"b', 4, "a closing '\"'"),
    ("wrong_count.csv", CSV_HEAD + "phones,0,0.5\n", 3, "4 fields"),
    ("overlap.csv", CSV_HEAD + "phones,0,0.5,a\nphones,0.4,1,b\n", 4, "overlapping intervals"),
    ("negative_duration.csv", CSV_HEAD + "phones,0,0.5,a\nphones,0.5,0.2,b\n", 4, "a negative duration"),
    ("huge_number.csv", CSV_HEAD + "phones,0,1e999,a\n", 3, "end_s in seconds"),
    ("bad_utf8.csv", (CSV_HEAD + "phones,0,1,caf\xe9\n").encode("latin-1"), 3, "valid UTF-8"),
    ("bad_header.csv", "tier,start,end,label\n", 1, "the header"),
    ("outside_range.csv", CSV_HEAD + "phones,0,2,a\n", 3, "within the document's range"),
    # ---- JSON
    ("truncated.json", tiers_json([(0, 0.5, "a"), (0.5, 1, "b")])[:-8], 6, "got end of file"),
    ("overlap.json", tiers_json([(0, 0.5, "a"), (0.4, 1, "b")]), 6, "overlapping intervals"),
    ("negative_duration.json", tiers_json([(0, 0.5, "a"), (0.5, 0.25, "b")]), 6, "a negative duration"),
    ("huge_number.json", tiers_json([(0, "1e999", "a")]), 5, "range of a double"),
    ("bad_utf8.json", tiers_json([(0, 1, "caf\xe9")]).encode("latin-1"), 5, "valid UTF-8"),
    ("wrong_type.json", tiers_json([(0, '"1"', "a")]), 5, "a number"),
    ("unknown_member.json", tiers_json([(0, 1, "a")]).replace('"label"', '"lable"'), 5, "one of the members"),
    ("deep.json", "[" * 1000, 1, "nested"),
    ("outside_range.json", tiers_json([(0, 2, "a")]), 5, "within the document's range"),
]


def main():
    manifest = ["# file\tline\tmessage substring (written by make_corpus.py)"]
    for name, content, line, needle in CASES:
        data = content if isinstance(content, bytes) else content.encode("utf-8")
        with open(os.path.join(HERE, name), "wb") as f:
            f.write(data)
        manifest.append("%s\t%d\t%s" % (name, line, needle))
    with open(os.path.join(HERE, "expected.tsv"), "w") as f:
        f.write("\n".join(manifest) + "\n")


if __name__ == "__main__":
    main()
