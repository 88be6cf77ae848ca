// `segcat templates list|show|remove -t STORE`: look into and edit a template store (SPEC §6).
#include "commands.hpp"
#include "segcat/core.hpp"
#include "segcat/objects.hpp"

#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

namespace segcat::cli {
namespace {

struct TemplatesOptions {
  std::string store;
  std::string category;
  std::optional<int> template_index;  // unset = all (show) / the whole category (remove)
};

const Category& requireCategory(const TemplateStore& store, const std::string& path,
                                const std::string& name) {
  if (const Category* c = store.find(name)) return *c;
  std::string have;
  for (const auto& c : store.categories) have += (have.empty() ? "" : ", ") + c.name;
  throw Error(path, "no category '" + name +
                        "' (the store has: " + (have.empty() ? std::string("none") : have) + ")");
}

void requireTemplate(const Category& c, const std::string& path, int index) {
  if (index >= static_cast<int>(c.templates.size())) {
    throw Error(path, "category '" + c.name + "' has no template " + std::to_string(index) +
                          " (it has " + std::to_string(c.templates.size()) + ")");
  }
}

void list(const TemplateStore& store, bool json) {
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& c : store.categories) {
      nlohmann::json templates = nlohmann::json::array();
      for (const auto& t : c.templates) {
        templates.push_back(
            {{"segments", t.segmentCount()}, {"samples", t.samples()}, {"source", t.source}});
      }
      out.push_back({{"category", c.name}, {"templates", std::move(templates)}});
    }
    std::cout << toJsonText(out, 2) << '\n';
    return;
  }
  if (store.categories.empty()) {
    std::cout << "(no categories)\n";
    return;
  }
  std::printf("%-20s %9s  %s\n", "category", "templates", "segments/samples per template");
  for (const auto& c : store.categories) {
    std::string per;
    for (const auto& t : c.templates) {
      per += (per.empty() ? "" : ", ") + std::to_string(t.segmentCount()) + "/" +
             std::to_string(t.samples());
    }
    std::printf("%-20s %9zu  %s\n", c.name.c_str(), c.templates.size(), per.c_str());
  }
}

void showTemplate(const ObjectTemplate& t, int index) {
  std::printf("template %d: %d segments, %lld samples%s%s\n", index, t.segmentCount(),
              static_cast<long long>(t.samples()), t.source.empty() ? "" : ", from ",
              t.source.c_str());
  std::printf("  %-4s", "ST");
  for (int f = 0; f < kSegmentFeatureCount; ++f) std::printf(" %17s", segmentFeatureName(f));
  std::printf("\n");
  for (int s = 0; s < t.segmentCount(); ++s) {
    std::printf("  %-4d", s);
    for (int f = 0; f < kSegmentFeatureCount; ++f) {
      if (t.segments[s].has(f)) {
        std::printf(" %8.3f ± %-6.3f", t.segments[s].mean(f), t.segments[s].stddev(f));
      } else {
        std::printf(" %17s", "-");  // not measured (the height without gravity)
      }
    }
    std::printf("\n");
  }
  for (int a = 0; a < t.segmentCount(); ++a) {
    for (int b = a + 1; b < t.segmentCount(); ++b) {
      const EdgeTemplate& e = t.edge(a, b);
      std::printf("  ET %d-%d: distance %.3f ± %.3f m, |n·n| %.3f ± %.3f\n", a, b,
                  e.mean(kDistance), e.stddev(kDistance), e.mean(kNormalDot), e.stddev(kNormalDot));
    }
  }
}

}  // namespace

void addTemplatesCommand(CLI::App& app, GlobalOptions& global) {
  auto options = std::make_shared<TemplatesOptions>();
  auto* cmd = app.add_subcommand("templates", "list, show or remove learned object templates");
  cmd->require_subcommand(1);

  auto* list_cmd = cmd->add_subcommand("list", "categories with their templates");
  list_cmd->add_option("-t,--templates", options->store, "template store (JSON)")->required();
  list_cmd->add_flag("--json", global.json, "print JSON");
  list_cmd->callback([options, &global] { list(loadTemplateStore(options->store), global.json); });

  auto* show_cmd = cmd->add_subcommand("show", "the statistics of a category's templates");
  show_cmd->add_option("-t,--templates", options->store, "template store (JSON)")->required();
  show_cmd->add_option("category", options->category, "category name")->required();
  show_cmd->add_option("--template", options->template_index, "only this template (0-based)")
      ->check(inRange(0, 1 << 30));
  show_cmd->add_flag("--json", global.json, "print the category as stored (JSON)");
  show_cmd->callback([options, &global] {
    const TemplateStore store = loadTemplateStore(options->store);
    const Category& c = requireCategory(store, options->store, options->category);
    if (options->template_index) requireTemplate(c, options->store, *options->template_index);
    if (global.json) {
      TemplateStore one;
      one.categories.push_back(c);
      if (options->template_index) {
        one.categories[0].templates = {c.templates[*options->template_index]};
      }
      std::cout << toJsonText(templateStoreToJson(one)["categories"][0], 2) << '\n';
      return;
    }
    std::printf("category %s: %zu template(s)\n", c.name.c_str(), c.templates.size());
    for (int k = 0; k < static_cast<int>(c.templates.size()); ++k) {
      if (!options->template_index || *options->template_index == k) {
        showTemplate(c.templates[k], k);
      }
    }
  });

  auto* remove_cmd = cmd->add_subcommand("remove", "remove a category or one of its templates");
  remove_cmd->add_option("-t,--templates", options->store, "template store (JSON)")->required();
  remove_cmd->add_option("category", options->category, "category name")->required();
  remove_cmd
      ->add_option("--template", options->template_index,
                   "remove only this template (0-based); the category stays")
      ->check(inRange(0, 1 << 30));
  remove_cmd->callback([options] {
    loadTemplateStore(options->store);  // a missing or broken store: its own error, never created
    std::size_t left = 0;
    updateTemplateStore(options->store, [&](TemplateStore& store) {
      const Category& found = requireCategory(store, options->store, options->category);
      if (options->template_index) {
        requireTemplate(found, options->store, *options->template_index);
        Category* c = store.find(options->category);
        c->templates.erase(c->templates.begin() + *options->template_index);
        left = c->templates.size();
      } else {
        store.removeCategory(options->category);
      }
    });
    if (options->template_index) {
      std::cout << "removed template " << *options->template_index << " of " << options->category
                << " (" << left << " left)\n";
    } else {
      std::cout << "removed category " << options->category << '\n';
    }
  });
}

}  // namespace segcat::cli
