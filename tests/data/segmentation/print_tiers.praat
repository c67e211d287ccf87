# Prints a TextGrid as Praat reads it, for textgrid_praat_test.cc:
#   praat --run print_tiers.praat /path/to/file.TextGrid
# Numbers print as Praat formats them (facework::FormatPraatNumber).
form Print tiers
  sentence Path
endform
Read from file: path$
xmin = Get start time
xmax = Get end time
n = Get number of tiers
writeInfoLine: "grid ", xmin, " ", xmax, " ", n
for i to n
  name$ = Get tier name: i
  isInt = Is interval tier: i
  if isInt
    k = Get number of intervals: i
    appendInfoLine: "tier ", i, " interval """, name$, """ ", k
    for j to k
      t0 = Get start time of interval: i, j
      t1 = Get end time of interval: i, j
      lab$ = Get label of interval: i, j
      appendInfoLine: t0, " ", t1, " """, lab$, """"
    endfor
  else
    k = Get number of points: i
    appendInfoLine: "tier ", i, " point """, name$, """ ", k
    for j to k
      t = Get time of point: i, j
      lab$ = Get label of point: i, j
      appendInfoLine: t, " """, lab$, """"
    endfor
  endif
endfor
