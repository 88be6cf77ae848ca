// The interactive selection of `segcat learn` (thesis Figures 5-4, 5-5): an OpenCV window shows
// the segmentation of the current frame, clicks toggle segments, Enter follows them.
#pragma once

#include "segcat/config.hpp"
#include "segcat/io.hpp"
#include "segcat/objects.hpp"

#include <string>

namespace segcat::cli {

// The window's title (tests find the window by it).
inline constexpr const char* kLearnWindowName = "segcat learn";

struct InteractiveLearning {
  std::string input;       // INPUT, opened with the command's reader flags
  std::string category;    // category the template is added to
  std::string store_path;  // where `store` is saved
  int first_frame = 0;     // first frame shown
};

// Prints the outcome of one learning run (segments, samples, frames, why it stopped) and, when it
// has samples, appends its template (with `template_source`) to `category` and saves the store;
// otherwise an Error naming `input` (the store is not written).
void saveLearnedTemplate(const TemplateLearner& learner, const std::string& category,
                         int selection_frame, int last_frame, const std::string& reason,
                         const std::string& template_source, const std::string& input,
                         const std::string& store_path, TemplateStore& store);

// Keys and mouse of the window, for `segcat learn --help`.
std::string learnWindowHelp();

// Runs the window until the user quits or learning ends; adds the learned template (if it has
// samples) to `store` and saves it. Error when there is no display.
void runInteractiveLearning(const InteractiveLearning& session, const SourceOptions& source,
                            const Config& config, TemplateStore& store);

}  // namespace segcat::cli
