// graspose board: print a marker board at exact scale, or write a default board file.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/io/image_io.h"
#include "graspose/rigid/board/board.h"

namespace graspose::app {
namespace {

struct BoardOptions {
  std::string board;
  std::string out;
  double dpi = 300.0;
  std::string paper = "A4";
  std::string write_default;
};

// The board for users who have none: a grid of 4 x 5 markers of 36 mm, 7 mm apart (165 x 208
// mm), DICT_6X6_250. With the scale bar and caption below it, it fits A4 and Letter paper at
// the default 10 mm margins, and its 20 markers keep at least 4 in view while the object
// hides some of them.
rigid::BoardConfig DefaultBoard() {
  rigid::BoardConfig board;
  board.type = rigid::BoardType::kGrid;
  board.markers_x = 4;
  board.markers_y = 5;
  board.marker_length_m = 0.036;
  board.marker_separation_m = 0.007;
  board.dictionary = "DICT_6X6_250";
  board.first_marker_id = 0;
  return board;
}

// A length rounded to whole micrometres, so that 0.165 m prints as 165 mm, not 164.99999.
double Micrometres(double metres) { return std::round(metres * 1e6); }

std::string Millimetres(double metres) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f mm", metres * 1000.0);
  return text;
}

}  // namespace

Command RegisterBoardCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new BoardOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "board",
      "Draw a marker board for printing at exact physical scale, print its sizes, or write a "
      "default board file");
  command.app->footer(
      "Examples:\n"
      "  graspose board --write-default board.json --out board.png\n"
      "  graspose board --board board.json --out board.png --dpi 600 --paper Letter\n"
      "Print board.png at 100% (no 'fit to page') and check that the scale bar measures 10 cm;\n"
      "measure a marker and correct marker_length_m in the board file if the printer scaled it.");
  command.app->add_option("--board", settings->board, "Board file (JSON)")
      ->check(CLI::ExistingFile);
  command.app->add_option("--out", settings->out, "Printable image to write (.png)");
  command.app->add_option("--dpi", settings->dpi, "Print resolution (dots per inch)")
      ->capture_default_str()
      ->check(CLI::Range(50.0, 1200.0));
  command.app->add_option("--paper", settings->paper, "Paper size")
      ->capture_default_str()
      ->check(CLI::IsMember({"A4", "A3", "Letter"}));
  command.app->add_option("--write-default", settings->write_default,
                          "Write the default board (4 x 5 markers of 36 mm, fits A4 and Letter) "
                          "to this file; it is also the board drawn when --board is not given");
  AddGlobalFlags(*command.app, options);
  command.run = [settings] {
    GRASPOSE_CHECK_ARG(!settings->board.empty() || !settings->write_default.empty(),
                       "graspose board: give --board FILE (a board to draw) or --write-default "
                       "FILE (write the default board)");
    if (!settings->write_default.empty()) {
      rigid::WriteBoardFile(settings->write_default, DefaultBoard());
    }
    const rigid::BoardConfig board =
        settings->board.empty() ? DefaultBoard() : rigid::ReadBoardFile(settings->board);
    rigid::BoardPrintOptions print;
    print.dpi = settings->dpi;
    print.paper = settings->paper;
    print.ValidateOrThrow();
    // Checks the fit (and the dictionary) even when nothing is drawn.
    const rigid::BoardPrintLayout layout = rigid::ComputeBoardPrintLayout(board, print);
    rigid::LoadBoardDictionaryInfo(board);
    if (!settings->out.empty()) {
      io::WriteImage(settings->out, rigid::DrawBoardImage(board, print));
    }

    const Eigen::Vector2d size = rigid::BoardSize(board);
    CommandResult result;
    result.data["board"] = rigid::ToJson(board);
    result.data["board_width_mm"] = Micrometres(size.x()) / 1000.0;
    result.data["board_height_mm"] = Micrometres(size.y()) / 1000.0;
    result.data["marker_length_mm"] = Micrometres(board.marker_length_m) / 1000.0;
    result.data["markers"] = board.MarkerCount();
    result.data["paper"] = settings->paper;
    result.data["landscape"] = layout.landscape;
    result.data["dpi"] = settings->dpi;
    result.data["image_width_px"] = layout.width_px;
    result.data["image_height_px"] = layout.height_px;
    if (board.type == rigid::BoardType::kGrid) {
      result.data["marker_separation_mm"] = Micrometres(board.marker_separation_m) / 1000.0;
    } else {
      result.data["square_length_mm"] = Micrometres(board.square_length_m) / 1000.0;
    }
    if (!settings->out.empty()) result.data["image"] = settings->out;
    if (!settings->write_default.empty()) result.data["board_file"] = settings->write_default;

    std::ostringstream text;
    text << rigid::BoardTypeName(board.type) << " board, " << board.MarkerCount()
         << " markers (ids " << board.first_marker_id << " to "
         << board.first_marker_id + board.MarkerCount() - 1 << ", "
         << (board.dictionary_file.empty() ? board.dictionary : board.dictionary_file.string())
         << "): " << Millimetres(size.x()) << " x " << Millimetres(size.y()) << "\n";
    text << "  marker side " << Millimetres(board.marker_length_m);
    if (board.type == rigid::BoardType::kGrid) {
      text << ", gap " << Millimetres(board.marker_separation_m);
    } else {
      text << ", square " << Millimetres(board.square_length_m);
    }
    text << "\n  on " << settings->paper << (layout.landscape ? " landscape" : " portrait")
         << " at " << settings->dpi << " dpi: " << layout.width_px << " x " << layout.height_px
         << " px\n";
    if (!settings->write_default.empty()) {
      text << "wrote the default board file " << settings->write_default << "\n";
    }
    if (!settings->out.empty()) {
      text << "wrote " << settings->out
           << ": print it at 100% (no 'fit to page') and check that the scale bar measures 10 cm";
    }
    result.text = text.str();
    return result;
  };
  return command;
}

}  // namespace graspose::app
