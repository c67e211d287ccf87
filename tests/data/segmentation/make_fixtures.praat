# Regenerates the Praat-written TextGrid fixtures in this folder:
#   praat --run make_fixtures.praat
# (Praat 6.3.07, Debian 12). Relative paths are relative to this script.
# tests/segmentation/textgrid_io_test.cc holds the same document in C++.
Create TextGrid: 0, 2.3, "phones words events empty", "events empty"
Insert boundary: 1, 0.1
Insert boundary: 1, 1/3
Insert boundary: 1, 1.1
Set interval text: 1, 2, "a"
Set interval text: 1, 3, "say ""hi"""
Set interval text: 1, 4, "b"
Insert boundary: 2, 0.1 + 0.2
Set interval text: 2, 1, "w1"
Insert point: 3, 0.5, "p1"
Insert point: 3, 1.7, ""
Save as text file: "praat_long.TextGrid"
Save as short text file: "praat_short.TextGrid"
# Non-ASCII labels make Praat write UTF-16 (big-endian, with a byte-order mark).
Set interval text: 2, 2, "café ü"
Set point text: 3, 2, "😀 smile"
Save as text file: "praat_utf16_long.TextGrid"
Save as short text file: "praat_utf16_short.TextGrid"
