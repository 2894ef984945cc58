// `rfdi figures FILE.mcap|REPORT.json --out DIR`: the seed paper's figures of a run, drawn with
// gnuplot as PNG and SVG, and an index.html that shows them with the report's numbers.
//
// From a recording (rfdi sim|run --record), per joint, decoded from its channels with the checks
// the services apply (common/dds/translate.h):
//   residual      the dead-zone residual D[eps] of seed eq. (28) with |eps| (the prediction error),
//                 the threshold mu (the one each residual sample carries) and the detection
//                 instants (rfdi/detector/detection): the seed's Figs. 2-4
//   ident_error   the identification error zeta~ = zeta_bar - zeta^ (seed eq. 13; rad/s^2) while the
//                 observer runs: Figs. 5-7
//   signature     the fault signature zeta^ (seed eq. 14) against the true zeta_bar = M^-1 zeta of
//                 rfdi/plant/truth: Figs. 8-10
//   signature_nm  the same in torque space: M(q) zeta^ against the true fault torque zeta, the
//                 error the report's "identification" measures
//   tracking      q against the reference q_d the controller tracked (seed eq. 27)
// and, from the report (attached to the recording as report.json, or a REPORT.json alone):
//   timeline      per joint the true fault onsets, detections and false alarms, diagnoses (class),
//                 responses (accommodation: action, applied or advisory) and alerts.
// A report alone holds no time series: only the timeline is drawn, and index.html says which
// figures need a recording.
// A recording cut off (a killed recorder, a truncated copy) or damaged (a chunk whose CRC fails)
// is drawn up to its last whole chunk before that, as the MCAP scan reads it. It holds no report (the recorder writes it last): the events and numbers are then those of a
// replay of the recording with its own settings up to there (replayed_report, rfdi replay), and
// index.html and stderr say so.
//
// DIR gets, per figure, NAME.dat (the data, documented in its header), NAME.gp (the gnuplot
// script; `gnuplot NAME.gp` in DIR draws it again) and NAME.png and NAME.svg; and index.html,
// report.json (and config.pbtxt from a recording). It is written whole or not at all: into a
// temporary directory beside it, renamed into place at the end. An existing DIR is replaced only
// if it is empty or a previous `rfdi figures` wrote it.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace rfdi {

struct FiguresFlags {
  std::string input;  // a recording (.mcap) or a report (JSON); told apart by the MCAP magic
  std::string out;
};

// Adds the `figures` subcommand.
CLI::App* add_figures_command(CLI::App& app, FiguresFlags& f);

// Draws the figures. Exit status: 0 written; 2 bad input, nothing written (an input that is
// neither an rfdi recording nor a report, naming the file and what is wrong, e.g. a recording
// damaged or cut off before its first whole chunk; an --out that cannot be written or holds something else); 1 a run-time
// failure, nothing written (gnuplot not found in PATH, or gnuplot failing: its messages are
// printed).
int draw_figures(const FiguresFlags& f);

}  // namespace rfdi
