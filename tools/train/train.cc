// kinrepair-train: trains the neural solver (Holden 2018's residual MLP) with LibTorch and writes a
// kinrepair neural model file (include/kinrepair/neural/model.h) plus a training log beside it.
// Built only with -DKINREPAIR_BUILD_TRAINER=ON and LibTorch found; see docs/neural.md and
// scripts/train-neural.sh for the command that made models/cmu41.krnn.
#include <torch/torch.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <future>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/progress.h"
#include "kinrepair/neural/model.h"
#include "kinrepair/neural/training_data.h"
#include "kinrepair/subject/subject.h"

namespace {

using namespace kinrepair;

struct NetImpl : torch::nn::Module {
  NetImpl(int inputs, int outputs, int width, int blocks) {
    input = register_module("input", torch::nn::Linear(inputs, width));
    for (int b = 0; b < blocks; ++b) {
      first.push_back(register_module(fmt::format("block{}_a", b), torch::nn::Linear(width, width)));
      second.push_back(register_module(fmt::format("block{}_b", b), torch::nn::Linear(width, width)));
    }
    output = register_module("output", torch::nn::Linear(width, outputs));
    // LeCun normal initialisation: N(0, 1 / fan_in), zero biases.
    torch::NoGradGuard guard;
    for (auto& m : modules(false)) {
      if (auto* l = m->as<torch::nn::Linear>()) {
        torch::nn::init::normal_(l->weight, 0.0, 1.0 / std::sqrt(static_cast<double>(l->weight.size(1))));
        torch::nn::init::zeros_(l->bias);
      }
    }
  }
  torch::Tensor forward(torch::Tensor x) {
    torch::Tensor h = torch::relu(input->forward(x));
    for (std::size_t b = 0; b < first.size(); ++b)
      h = torch::relu(h + second[b]->forward(torch::relu(first[b]->forward(h))));
    return output->forward(h);
  }
  torch::nn::Linear input{nullptr}, output{nullptr};
  std::vector<torch::nn::Linear> first, second;
};
TORCH_MODULE(Net);

void copy_linear(const torch::nn::Linear& l, NeuralLayer& out) {
  const torch::Tensor w = l->weight.detach().to(torch::kCPU).contiguous();
  const torch::Tensor b = l->bias.detach().to(torch::kCPU).contiguous();
  const float* pw = w.data_ptr<float>();
  const float* pb = b.data_ptr<float>();
  const int rows = static_cast<int>(w.size(0)), cols = static_cast<int>(w.size(1));
  out.weight.resize(rows, cols);
  out.bias.resize(rows);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) out.weight(r, c) = pw[static_cast<std::size_t>(r) * cols + c];
    out.bias(r) = pb[r];
  }
}

struct Batch {
  std::vector<float> in, out;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kinrepair-train: train the neural solver (Holden 2018) on the shared motion data"};
  std::string data_dir = "../shared/data", out_path = "models/cmu41.krnn", log_path, eval_only, device_name = "auto";
  std::vector<std::string> placement_subjects;
  int width = 512, blocks = 3, batch = 256, threads = 2, frame_step = 2, val_samples = 8192, eval_every = 250;
  int patience = 12, lr_patience = 4, check_count = 8, eval_samples = 20000;
  long max_steps = 1000000;
  double max_minutes = 50.0, lr = 1e-3, weight_decay = 1e-5, translation_weight = 10.0, min_sigma = 0.015,
         widen = 1.5, max_sigma = 0.04;
  std::uint64_t seed = 1;
  app.add_option("--data", data_dir, "shared data folder (SOURCES.md)");
  app.add_option("-o,--out", out_path, "model file to write");
  app.add_option("--log", log_path, "training log (default: the model path with .train.log)");
  app.add_option("--placement-subject", placement_subjects,
                 "calibrated subject JSON(s) whose marker placements give the offset spread");
  app.add_option("--width", width, "units per hidden layer");
  app.add_option("--blocks", blocks, "residual blocks");
  app.add_option("--batch", batch, "samples per step");
  app.add_option("--lr", lr, "AmsGrad learning rate");
  app.add_option("--weight-decay", weight_decay, "L2 weight decay");
  app.add_option("--translation-weight", translation_weight, "loss weight of translations (per metre) vs rotation entries");
  app.add_option("--threads", threads, "CPU threads (LibTorch and the data generator)");
  app.add_option("--frame-step", frame_step, "use every N-th motion frame");
  app.add_option("--val-samples", val_samples, "fixed validation samples");
  app.add_option("--eval-every", eval_every, "steps between validations");
  app.add_option("--patience", patience, "validations without improvement before stopping");
  app.add_option("--lr-patience", lr_patience, "validations without improvement before halving the learning rate");
  app.add_option("--max-steps", max_steps, "step limit");
  app.add_option("--max-minutes", max_minutes, "wall-clock limit of the training loop");
  app.add_option("--seed", seed, "seed of everything (torch::manual_seed and the data)");
  app.add_option("--min-sigma", min_sigma, "least offset spread per axis, metres");
  app.add_option("--widen", widen, "factor on the measured offset spread");
  app.add_option("--max-sigma", max_sigma, "largest offset spread per axis, metres");
  app.add_option("--eval-samples", eval_samples, "held-out samples for the final accuracy figures");
  app.add_option("--eval-only", eval_only, "only evaluate this model on the held-out split");
  app.add_option("--device", device_name, "auto, cpu or cuda");
  CLI11_PARSE(app, argc, argv);
  if (log_path.empty()) {
    log_path = out_path;
    const auto dot = log_path.rfind(".krnn");
    if (dot != std::string::npos) log_path.resize(dot);
    log_path += ".train.log";
  }
  std::ostringstream command;
  for (int i = 0; i < argc; ++i) command << (i ? " " : "") << argv[i];

  try {
    torch::manual_seed(seed);
    torch::set_num_threads(threads);
    const bool cuda = device_name == "cuda" || (device_name == "auto" && torch::cuda::is_available());
    const torch::Device device = cuda ? torch::Device(torch::kCUDA) : torch::Device(torch::kCPU);
    const auto t0 = std::chrono::steady_clock::now();
    auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };

    const Subject tmpl = load_template("cmu41");
    std::vector<std::string> joints;
    for (const Joint& j : tmpl.skeleton.joints()) joints.push_back(j.name);
    const NeuralDataSplit split = neural_data_split(data_dir);
    const NeuralCorpus train_corpus = NeuralCorpus::load(split.train, joints, frame_step, threads);
    const NeuralCorpus val_corpus = NeuralCorpus::load(split.validation, joints, frame_step, threads);
    std::vector<Subject> calibrated;
    for (const std::string& p : placement_subjects) calibrated.push_back(read_subject(p));
    const NeuralPlacement placement = NeuralPlacement::from_subjects(tmpl, calibrated, joints, min_sigma, widen, max_sigma);
    const std::vector<std::string> torso = {"C7", "T10", "CLAV", "STRN", "RBAC", "LFWT", "RFWT", "LBWT", "RBWT"};
    NeuralSampler train_sampler(train_corpus, placement, torso);
    NeuralSampler val_sampler(val_corpus, placement, torso);
    val_sampler.set_torso_layout(train_sampler.torso_layout());
    std::fprintf(stderr, "data: %zu training files (%zu frames), %zu validation files (%zu frames), %.1f s\n",
                 split.train.size(), train_corpus.frames.size(), split.validation.size(), val_corpus.frames.size(),
                 seconds());
    std::string sigma_text;
    for (int k = 0; k < train_sampler.num_markers(); ++k)
      sigma_text += fmt::format("{} {:.1f}/{:.1f}/{:.1f} (measured {:.1f}/{:.1f}/{:.1f}) cm; ", placement.labels[k],
                                100 * placement.sigma[k].x(), 100 * placement.sigma[k].y(), 100 * placement.sigma[k].z(),
                                100 * placement.measured_sigma[k].x(), 100 * placement.measured_sigma[k].y(),
                                100 * placement.measured_sigma[k].z());
    std::fprintf(stderr, "offset spread: %s\n", sigma_text.c_str());

    NeuralSampler holden_val = val_sampler;  // Holden's per-frame corruption only
    holden_val.options().group_probability = 0.0;
    holden_val.options().swap_probability = 0.0;
    auto evaluate = [&](const NeuralModel& model) {
      nlohmann::json e;
      const NeuralAccuracy clean = evaluate_neural_model(model, val_sampler, 7001, eval_samples, false, threads);
      const NeuralAccuracy hold = evaluate_neural_model(model, holden_val, 7002, eval_samples, true, threads);
      const NeuralAccuracy all = evaluate_neural_model(model, val_sampler, 7003, eval_samples, true, threads);
      auto row = [&](const NeuralAccuracy& a) {
        nlohmann::json r{{"position_cm", 100.0 * a.position_m}, {"rotation_deg", a.rotation_rad * 180.0 / M_PI},
                         {"samples", a.samples}};
        if (!eval_only.empty()) {  // per joint only on request (kept out of the model header)
          for (std::size_t j = 0; j < a.joint_position_m.size(); ++j)
            r["joints"][joints[j]] = {std::round(1000.0 * a.joint_position_m[j]) / 10.0,
                                      std::round(10.0 * a.joint_rotation_rad[j] * 180.0 / M_PI) / 10.0};
        }
        return r;
      };
      e["clean"] = row(clean);
      e["holden"] = row(hold);
      e["training_corruption"] = row(all);
      return e;
    };

    if (!eval_only.empty()) {
      const NeuralModel model = read_neural_model(eval_only);
      val_sampler.set_torso_layout(model.torso_layout);
      holden_val.set_torso_layout(model.torso_layout);
      const nlohmann::json e = evaluate(model);
      std::printf("%s\n", e.dump(2).c_str());
      return 0;
    }

    NeuralModel model = train_sampler.model_header("cmu41", width, blocks);
    train_sampler.statistics(seed + 1000, 65536, model.input_mean, model.input_std, model.output_mean,
                             model.output_std, threads);
    const int ni = model.num_inputs(), no = model.num_outputs();
    const torch::Tensor in_mean = torch::from_blob(model.input_mean.data(), {ni}, torch::kFloat).clone().to(device);
    const torch::Tensor in_std = torch::from_blob(model.input_std.data(), {ni}, torch::kFloat).clone().to(device);
    const torch::Tensor out_mean = torch::from_blob(model.output_mean.data(), {no}, torch::kFloat).clone().to(device);
    const torch::Tensor out_std = torch::from_blob(model.output_std.data(), {no}, torch::kFloat).clone().to(device);
    std::vector<float> col_weight(static_cast<std::size_t>(no));
    for (int i = 0; i < no; ++i) col_weight[i] = (i % 12) < 9 ? 1.0f : static_cast<float>(translation_weight);
    const torch::Tensor loss_weight =
        torch::from_blob(col_weight.data(), {no}, torch::kFloat).clone().to(device) / static_cast<float>(model.num_joints());

    // Fixed validation set (corrupted with the training corruption, fixed seed).
    Batch val;
    val.in.resize(static_cast<std::size_t>(val_samples) * ni);
    val.out.resize(static_cast<std::size_t>(val_samples) * no);
    val_sampler.sample(seed + 5000, val_samples, val.in.data(), val.out.data(), threads, 1);
    const torch::Tensor val_x =
        ((torch::from_blob(val.in.data(), {val_samples, ni}, torch::kFloat).to(device)) - in_mean) / in_std;
    const torch::Tensor val_y = torch::from_blob(val.out.data(), {val_samples, no}, torch::kFloat).clone().to(device);

    Net net(ni, no, width, blocks);
    net->to(device);
    torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(lr).amsgrad(true).weight_decay(weight_decay));
    auto loss_of = [&](const torch::Tensor& y_norm, const torch::Tensor& target) {
      return ((y_norm * out_std + out_mean - target).abs() * loss_weight).sum(1).mean();
    };
    auto validate = [&] {
      torch::NoGradGuard guard;
      net->eval();
      double total = 0.0;
      for (int first = 0; first < val_samples; first += 2048) {
        const int n = std::min(2048, val_samples - first);
        total += loss_of(net->forward(val_x.narrow(0, first, n)), val_y.narrow(0, first, n)).item<double>() * n;
      }
      net->train();
      return total / val_samples;
    };

    auto make_batch = [&](long step) {
      Batch b;
      b.in.resize(static_cast<std::size_t>(batch) * ni);
      b.out.resize(static_cast<std::size_t>(batch) * no);
      train_sampler.sample(seed * 1000003ull + static_cast<std::uint64_t>(step), batch, b.in.data(), b.out.data(), 1, 1);
      return b;
    };

    std::ofstream log(log_path);
    log << "# kinrepair-train log: " << command.str() << "\n";
    log << fmt::format("# {} training files, {} frames; {} validation files, {} frames; width {}, blocks {}, {} weights\n",
                       split.train.size(), train_corpus.frames.size(), split.validation.size(),
                       val_corpus.frames.size(), width, blocks, model.num_weights());
    log << "step,samples,seconds,lr,train_loss,val_loss\n";
    const double v0 = validate();
    log << fmt::format("0,0,{:.1f},{:g},,{:.6f}\n", seconds(), lr, v0) << std::flush;
    std::fprintf(stderr, "step 0: val loss %.5f\n", v0);

    ProgressOptions po;
    po.unit = "samples";
    po.style = ProgressOptions::Style::kLines;
    po.line_interval_s = 60.0;
    Progress progress("train", static_cast<std::int64_t>(max_steps) * batch, po);
    std::vector<torch::Tensor> best;
    double best_val = v0, running = 0.0, current_lr = lr;
    long best_step = 0, step = 0;
    int since_best = 0, since_lr = 0, running_n = 0;
    const double loop_start = seconds();
    std::string stop_reason = "max steps";
    std::future<Batch> next = std::async(std::launch::async, make_batch, 0L);
    for (step = 1; step <= max_steps; ++step) {
      Batch b = next.get();
      next = std::async(std::launch::async, make_batch, step);
      const torch::Tensor x =
          (torch::from_blob(b.in.data(), {batch, ni}, torch::kFloat).to(device) - in_mean) / in_std;
      const torch::Tensor y = torch::from_blob(b.out.data(), {batch, no}, torch::kFloat).to(device);
      opt.zero_grad();
      torch::Tensor loss = loss_of(net->forward(x), y);
      loss.backward();
      opt.step();
      running += loss.item<double>();
      ++running_n;
      progress.advance(batch);
      if (step % eval_every == 0) {
        const double v = validate();
        const double t = seconds();
        log << fmt::format("{},{},{:.1f},{:g},{:.6f},{:.6f}\n", step, step * batch, t, current_lr,
                           running / running_n, v)
            << std::flush;
        std::fprintf(stderr, "step %ld: train %.5f val %.5f (best %.5f) lr %g, %.0f samples/s, %.1f min\n", step,
                     running / running_n, v, best_val, current_lr, step * batch / (t - loop_start), t / 60.0);
        running = 0.0;
        running_n = 0;
        // The total the progress line counts towards: the step limit or what the wall-clock limit
        // leaves at the rate so far, whichever comes first (so its time left is the real one).
        const double rate = step * batch / std::max(1e-9, t - loop_start);
        const double by_time = step * batch + rate * std::max(0.0, max_minutes * 60.0 - (t - loop_start));
        progress.set_total(static_cast<std::int64_t>(std::min(static_cast<double>(max_steps) * batch, by_time)));
        if (v < best_val) {
          best_val = v;
          best_step = step;
          since_best = since_lr = 0;
          best.clear();
          for (const auto& p : net->parameters()) best.push_back(p.detach().clone());
        } else {
          ++since_best;
          if (++since_lr >= lr_patience) {
            current_lr *= 0.5;
            for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(current_lr);
            since_lr = 0;
          }
          if (since_best >= patience) {
            stop_reason = "early stopping (validation loss did not improve)";
            break;
          }
        }
        if ((t - loop_start) / 60.0 >= max_minutes) {
          stop_reason = "wall-clock limit";
          break;
        }
      }
    }
    next.wait();
    progress.finish();
    const double train_seconds = seconds() - loop_start;
    if (!best.empty()) {
      torch::NoGradGuard guard;
      auto params = net->parameters();
      for (std::size_t i = 0; i < params.size(); ++i) params[i].copy_(best[i]);
    }
    net->eval();
    net->to(torch::kCPU);

    copy_linear(net->input, model.layers[0]);
    for (int k = 0; k < blocks; ++k) {
      copy_linear(net->first[static_cast<std::size_t>(k)], model.layers[static_cast<std::size_t>(1 + 2 * k)]);
      copy_linear(net->second[static_cast<std::size_t>(k)], model.layers[static_cast<std::size_t>(2 + 2 * k)]);
    }
    copy_linear(net->output, model.layers.back());
    // Check vectors: raw validation inputs and LibTorch's de-normalised outputs for them.
    {
      torch::NoGradGuard guard;
      const int nc = std::min(check_count, val_samples);
      const torch::Tensor xin = torch::from_blob(val.in.data(), {nc, ni}, torch::kFloat).clone();
      const torch::Tensor yout = (net->forward((xin - in_mean.cpu()) / in_std.cpu()) * out_std.cpu() + out_mean.cpu())
                                     .contiguous();
      for (int i = 0; i < nc; ++i) {
        model.check_inputs.emplace_back(val.in.begin() + static_cast<std::ptrdiff_t>(i) * ni,
                                        val.in.begin() + static_cast<std::ptrdiff_t>(i + 1) * ni);
        const float* p = yout.data_ptr<float>() + static_cast<std::size_t>(i) * no;
        model.check_outputs.emplace_back(p, p + no);
      }
    }
    nlohmann::json facts;
    facts["command"] = command.str();
    facts["trainer"] = "kinrepair-train (LibTorch " TORCH_VERSION ")";
    facts["device"] = cuda ? "cuda" : "cpu";
    facts["threads"] = threads;
    facts["seed"] = seed;
    auto relative = [&](const std::vector<std::string>& files) {
      std::vector<std::string> r;
      for (const std::string& f : files) r.push_back(std::filesystem::path(f).lexically_relative(data_dir).string());
      return r;
    };
    facts["data"] = "paths relative to the shared data folder (../shared/data/SOURCES.md)";
    facts["train_files"] = relative(train_corpus.files);
    facts["validation_files"] = relative(val_corpus.files);
    facts["frame_step"] = frame_step;
    facts["placement_subjects"] = placement_subjects;
    facts["offset_sigma"] = {{"min", min_sigma}, {"widen", widen}, {"max", max_sigma}};
    facts["steps"] = step > max_steps ? max_steps : step;
    facts["best_step"] = best_step;
    facts["batch"] = batch;
    facts["lr"] = lr;
    facts["weight_decay"] = weight_decay;
    facts["translation_weight"] = translation_weight;
    facts["val_loss"] = best_val;
    facts["train_seconds"] = train_seconds;
    facts["stop"] = stop_reason;
    const nlohmann::json accuracy = evaluate(model);
    facts["held_out_accuracy"] = accuracy;
    model.training_json = facts.dump();
    write_neural_model(out_path, model);
    log << "# stop: " << stop_reason << fmt::format(" after {:.1f} min; best val loss {:.6f} at step {}\n",
                                                   train_seconds / 60.0, best_val, best_step);
    log << "# held-out accuracy (Eigen forward, " << eval_samples << " samples each): " << accuracy.dump() << "\n";
    std::fprintf(stderr, "wrote %s (%zu weights); best val loss %.5f at step %ld; %s\n%s\n", out_path.c_str(),
                 model.num_weights(), best_val, best_step, stop_reason.c_str(), accuracy.dump(2).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kinrepair-train: %s\n", e.what());
    return 1;
  }
  return 0;
}
