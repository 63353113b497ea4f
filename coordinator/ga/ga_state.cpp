// GaState: the consistency check used before Restore() and the text form stored by the
// coordinator. Text layout (one record per line, fields separated by one space):
//
//   galimo_ga_state 1
//   generation <g>
//   rng <w0> <w1> <w2> <w3>                       (16 hex digits each)
//   population <n>      then n lines: <55 bits> <fitness>
//   pending <m>         then m lines: <55 bits>
//   history <h>         then h lines: <generation> <best_fitness> <mean_fitness> <55 bits>
//
// Doubles use std::to_chars' shortest round-trip form, so parsing gives back the same bits.

#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>
#include <type_traits>
#include <vector>

#include "coordinator/ga/ga_engine.hpp"

namespace galimo {

namespace {

constexpr std::string_view kMagic = "galimo_ga_state";
constexpr int kFormatVersion = 1;

int ExpectedPending(const GaOptions& options, int generation) {
  if (generation >= options.generations) return 0;
  if (generation == 0) return options.population;
  if (options.mode == GaMode::kGenerational) return options.population - options.elitism;
  return 2 * options.pairs_per_iteration;
}

Status SizeError(const std::string& field, std::size_t got, int expected) {
  return Status::Error("GaState " + field + " has " + std::to_string(got) + " entries, expected " +
                       std::to_string(expected));
}

bool ValidFitness(double fitness) { return std::isfinite(fitness) && fitness >= 0.0; }

}  // namespace

Status CheckGaState(const GaOptions& options, const GaState& state) {
  if (state.generation < 0 || state.generation > options.generations) {
    return Status::Error("GaState generation = " + std::to_string(state.generation) +
                         " is outside [0, generations = " + std::to_string(options.generations) +
                         "]");
  }
  if (state.history.size() != std::size_t(state.generation)) {
    return SizeError("history", state.history.size(), state.generation);
  }
  const int population = state.generation == 0 ? 0 : options.population;
  if (state.population.size() != std::size_t(population)) {
    return SizeError("population", state.population.size(), population);
  }
  const int pending = ExpectedPending(options, state.generation);
  if (state.pending.size() != std::size_t(pending)) {
    return SizeError("pending", state.pending.size(), pending);
  }
  for (std::size_t i = 0; i < state.population.size(); ++i) {
    if (!ValidFitness(state.population[i].fitness)) {
      return Status::Error("GaState population[" + std::to_string(i) +
                           "].fitness is not a finite number >= 0");
    }
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Writing.

namespace {

void AppendDouble(std::string* out, double value) {
  char buffer[40];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  out->append(buffer, end);
}

void AppendCount(std::string* out, std::string_view keyword, std::size_t count) {
  out->append(keyword);
  out->append(" ").append(std::to_string(count)).append("\n");
}

}  // namespace

std::string SerializeGaState(const GaState& state) {
  std::string out;
  out += std::string(kMagic) + " " + std::to_string(kFormatVersion) + "\n";
  out += "generation " + std::to_string(state.generation) + "\nrng";
  for (std::uint64_t word : state.rng) {
    char buffer[20];
    std::snprintf(buffer, sizeof buffer, " %016llx", static_cast<unsigned long long>(word));
    out += buffer;
  }
  AppendCount(&out, "\npopulation", state.population.size());
  for (const Individual& individual : state.population) {
    out.append(individual.chromosome.ToString()).append(" ");
    AppendDouble(&out, individual.fitness);
    out += "\n";
  }
  AppendCount(&out, "pending", state.pending.size());
  for (const Chromosome& chromosome : state.pending) out += chromosome.ToString() + "\n";
  AppendCount(&out, "history", state.history.size());
  for (const GenerationSummary& summary : state.history) {
    out.append(std::to_string(summary.generation)).append(" ");
    AppendDouble(&out, summary.best_fitness);
    out += " ";
    AppendDouble(&out, summary.mean_fitness);
    out.append(" ").append(summary.best_chromosome.ToString()).append("\n");
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Reading: a line cursor that knows its line number, and one parser per field type. Every error
// reads "GaState line <n> (<field>): <what is wrong>".

namespace {

class LineCursor {
 public:
  explicit LineCursor(std::string_view text) : text_(text) {}

  // The next line split at single spaces into exactly `count` tokens.
  Status Next(std::string_view field, std::size_t count, std::vector<std::string_view>* tokens) {
    ++line_;
    if (position_ >= text_.size()) return Error(field, "missing (the text ends early)");
    std::size_t end = text_.find('\n', position_);
    if (end == std::string_view::npos) end = text_.size();
    const std::string_view line = text_.substr(position_, end - position_);
    position_ = end + 1;
    tokens->clear();
    for (std::size_t start = 0; start <= line.size();) {
      std::size_t space = line.find(' ', start);
      if (space == std::string_view::npos) space = line.size();
      tokens->push_back(line.substr(start, space - start));
      start = space + 1;
    }
    if (tokens->size() != count) {
      return Error(field, "expected " + std::to_string(count) + " fields, got '" +
                              std::string(line) + "'");
    }
    return Status::Ok();
  }

  bool AtEnd() const { return position_ >= text_.size(); }

  Status Error(std::string_view field, const std::string& message) const {
    return Status::Error("GaState line " + std::to_string(line_) + " (" + std::string(field) +
                         "): " + message);
  }

 private:
  std::string_view text_;
  std::size_t position_ = 0;
  int line_ = 0;
};

template <class T>
Status ParseNumber(const LineCursor& cursor, std::string_view field, std::string_view token,
                   T* value, int base_or_zero = 10) {
  std::from_chars_result result;
  if constexpr (std::is_floating_point_v<T>) {
    result = std::from_chars(token.data(), token.data() + token.size(), *value);
  } else {
    result = std::from_chars(token.data(), token.data() + token.size(), *value, base_or_zero);
  }
  if (token.empty() || result.ec != std::errc() || result.ptr != token.data() + token.size()) {
    return cursor.Error(field, std::string("'").append(token).append("' is not a valid number"));
  }
  return Status::Ok();
}

Status ParseFitness(const LineCursor& cursor, std::string_view field, std::string_view token,
                    double* value) {
  if (Status s = ParseNumber(cursor, field, token, value); !s.ok()) return s;
  if (!ValidFitness(*value)) return cursor.Error(field, "must be a finite number >= 0");
  return Status::Ok();
}

Status ParseBits(const LineCursor& cursor, std::string_view field, std::string_view token,
                 Chromosome* chromosome) {
  StatusOr<Chromosome> parsed = Chromosome::Parse(token);
  if (!parsed.ok()) return cursor.Error(field, parsed.message());
  *chromosome = *parsed;
  return Status::Ok();
}

// "<keyword> <count>" with a non-negative count.
Status ParseCount(LineCursor& cursor, std::string_view keyword, std::size_t* count) {
  std::vector<std::string_view> tokens;
  if (Status s = cursor.Next(keyword, 2, &tokens); !s.ok()) return s;
  if (tokens[0] != keyword) {
    return cursor.Error(keyword, "expected '" + std::string(keyword) + " <count>', got '" +
                                     std::string(tokens[0]) + "'");
  }
  return ParseNumber(cursor, keyword, tokens[1], count);
}

std::string Indexed(std::string_view name, std::size_t i, std::string_view member) {
  return std::string(name) + "[" + std::to_string(i) + "]" + std::string(member);
}

Status ParseHeader(LineCursor& cursor, GaState* state) {
  std::vector<std::string_view> tokens;
  if (Status s = cursor.Next("format", 2, &tokens); !s.ok()) return s;
  if (tokens[0] != kMagic || tokens[1] != std::to_string(kFormatVersion)) {
    return cursor.Error("format", "expected '" + std::string(kMagic) + " " +
                                      std::to_string(kFormatVersion) + "'");
  }
  if (Status s = cursor.Next("generation", 2, &tokens); !s.ok()) return s;
  if (tokens[0] != "generation") return cursor.Error("generation", "expected 'generation <g>'");
  if (Status s = ParseNumber(cursor, "generation", tokens[1], &state->generation); !s.ok()) {
    return s;
  }
  if (Status s = cursor.Next("rng", 5, &tokens); !s.ok()) return s;
  if (tokens[0] != "rng") return cursor.Error("rng", "expected 'rng <4 hex words>'");
  for (std::size_t w = 0; w < state->rng.size(); ++w) {
    if (Status s = ParseNumber(cursor, Indexed("rng", w, ""), tokens[w + 1], &state->rng[w], 16);
        !s.ok()) {
      return s;
    }
  }
  return Status::Ok();
}

Status ParsePopulation(LineCursor& cursor, GaState* state) {
  std::size_t count = 0;
  if (Status s = ParseCount(cursor, "population", &count); !s.ok()) return s;
  std::vector<std::string_view> tokens;
  for (std::size_t i = 0; i < count; ++i) {
    Individual individual;
    if (Status s = cursor.Next(Indexed("population", i, ""), 2, &tokens); !s.ok()) return s;
    if (Status s = ParseBits(cursor, Indexed("population", i, ".chromosome"), tokens[0],
                             &individual.chromosome);
        !s.ok()) {
      return s;
    }
    if (Status s = ParseFitness(cursor, Indexed("population", i, ".fitness"), tokens[1],
                                &individual.fitness);
        !s.ok()) {
      return s;
    }
    state->population.push_back(individual);
  }
  return Status::Ok();
}

Status ParsePending(LineCursor& cursor, GaState* state) {
  std::size_t count = 0;
  if (Status s = ParseCount(cursor, "pending", &count); !s.ok()) return s;
  std::vector<std::string_view> tokens;
  for (std::size_t i = 0; i < count; ++i) {
    Chromosome chromosome;
    if (Status s = cursor.Next(Indexed("pending", i, ""), 1, &tokens); !s.ok()) return s;
    if (Status s = ParseBits(cursor, Indexed("pending", i, ""), tokens[0], &chromosome); !s.ok()) {
      return s;
    }
    state->pending.push_back(chromosome);
  }
  return Status::Ok();
}

Status ParseSummary(const LineCursor& cursor, std::size_t i,
                    const std::vector<std::string_view>& tokens, GenerationSummary* summary) {
  if (Status s = ParseNumber(cursor, Indexed("history", i, ".generation"), tokens[0],
                             &summary->generation);
      !s.ok()) {
    return s;
  }
  if (Status s = ParseFitness(cursor, Indexed("history", i, ".best_fitness"), tokens[1],
                              &summary->best_fitness);
      !s.ok()) {
    return s;
  }
  if (Status s = ParseFitness(cursor, Indexed("history", i, ".mean_fitness"), tokens[2],
                              &summary->mean_fitness);
      !s.ok()) {
    return s;
  }
  return ParseBits(cursor, Indexed("history", i, ".best_chromosome"), tokens[3],
                   &summary->best_chromosome);
}

Status ParseHistory(LineCursor& cursor, GaState* state) {
  std::size_t count = 0;
  if (Status s = ParseCount(cursor, "history", &count); !s.ok()) return s;
  std::vector<std::string_view> tokens;
  for (std::size_t i = 0; i < count; ++i) {
    GenerationSummary summary;
    if (Status s = cursor.Next(Indexed("history", i, ""), 4, &tokens); !s.ok()) return s;
    if (Status s = ParseSummary(cursor, i, tokens, &summary); !s.ok()) return s;
    state->history.push_back(summary);
  }
  return Status::Ok();
}

}  // namespace

StatusOr<GaState> ParseGaState(std::string_view text) {
  LineCursor cursor(text);
  GaState state;
  if (Status s = ParseHeader(cursor, &state); !s.ok()) return s;
  if (Status s = ParsePopulation(cursor, &state); !s.ok()) return s;
  if (Status s = ParsePending(cursor, &state); !s.ok()) return s;
  if (Status s = ParseHistory(cursor, &state); !s.ok()) return s;
  if (!cursor.AtEnd()) {
    std::vector<std::string_view> tokens;
    (void)cursor.Next("end", 0, &tokens);
    return cursor.Error("end", "unexpected text after the history");
  }
  return state;
}

}  // namespace galimo
