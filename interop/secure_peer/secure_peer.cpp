// secure_peer: a secured non-Rust ROS 2 peer for the secured rodr nodes, on eProsima Fast DDS 2.9
// (Debian's libfastrtps-dev) with its builtin DDS Security plugins (PKI-DH, Access-Permissions,
// AES-GCM-GMAC).
//
// It loads an SROS2 enclave as rcl does: security only with ROS_SECURITY_ENABLE=true; the enclave
// from ROS_SECURITY_ENCLAVE_OVERRIDE, else --enclave, else "/"; the folder
// $ROS_SECURITY_KEYSTORE/enclaves/<enclave>; with ROS_SECURITY_STRATEGY=Enforce a missing folder or
// file is an error (exit 2), with another strategy it runs unsecured. The six files go to the
// participant's property QoS under the names rmw_fastrtps_cpp uses.
//
//   secure_peer [OPTIONS] echo TOPIC:TYPE [TOPIC:TYPE ...]   read, count (and print) samples
//   secure_peer [OPTIONS] plant                              a lockstep plant (publishes /joint_states)
//
// See interop/README.md ("secure_peer") for the options, the output and the exit codes.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>

#include <chrono>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <sys/stat.h>
#include <thread>
#include <vector>

#include "ros_msgsPubSubTypes.h"

using namespace eprosima::fastdds::dds;
using eprosima::fastdds::rtps::UDPv4TransportDescriptor;
using JointState = sensor_msgs::msg::dds_::JointState_;
using Float64MultiArray = std_msgs::msg::dds_::Float64MultiArray_;
using Clock = rosgraph_msgs::msg::dds_::Clock_;

namespace {

volatile std::sig_atomic_t stop_requested = 0;
void on_signal(int) { stop_requested = 1; }

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

[[noreturn]] void die(int code, const std::string& msg) {
  std::fprintf(stderr, "secure_peer: %s\n", msg.c_str());
  Log::Flush();
  std::exit(code);
}

[[noreturn]] void usage() {
  std::fputs(
      "usage: secure_peer [OPTIONS] echo TOPIC:TYPE [TOPIC:TYPE ...]\n"
      "       secure_peer [OPTIONS] plant\n"
      "TYPE: JointState | Float64MultiArray | Clock (or sensor_msgs/msg/JointState, ...)\n"
      "TOPIC: a ROS name (/joint_states) or a DDS name (rt/joint_states)\n"
      "options:\n"
      "  --enclave PATH    SROS2 enclave (ROS_SECURITY_ENCLAVE_OVERRIDE wins, as in rcl; default /)\n"
      "  --count N         echo: done (exit 0) once every topic has N samples;\n"
      "                    plant: N joint states, each sent once the previous one is answered (required)\n"
      "  --timeout S       after the match: exit 1 if --count is not reached within S s (default 60)\n"
      "  --idle S          echo: also done (exit 0) once no sample has come for S s after the first one\n"
      "  --wait S          exit 1 unless every endpoint is matched within S s (default 60); echo: a\n"
      "                    writer on every topic; plant: a /joint_states reader and a /motor_voltages writer\n"
      "  --print           one JSON line per sample received (echo) or answer (plant) on stdout\n"
      "  --sigma S         plant: sample k is stamped k*S s (default 0.001)\n"
      "  --resend S        plant: send a state again when no answer came within S s (default 1)\n"
      "  --log-level L     Fast DDS's log on stderr: error (default) | warning | info\n"
      "The last stdout line is a JSON summary. Exit 0 done, 1 timeout / no peer, 2 usage or security setup.\n",
      stderr);
  std::exit(2);
}

// ------------------------------------------------------------------ JSON output

void print_string(const std::string& s) {
  std::putchar('"');
  for (char c : s) {
    if (c == '"' || c == '\\') std::printf("\\%c", c);
    else if (static_cast<unsigned char>(c) < 0x20) std::printf("\\u%04x", c);
    else std::putchar(c);
  }
  std::putchar('"');
}

void print_doubles(const std::vector<double>& v) {
  std::putchar('[');
  for (size_t i = 0; i < v.size(); i++) {
    if (i) std::fputs(", ", stdout);
    double x = v[i];
    if (std::isnan(x)) std::fputs("\"NaN\"", stdout);
    else if (std::isinf(x)) std::fputs(x > 0 ? "\"Infinity\"" : "\"-Infinity\"", stdout);
    else std::printf("%.17g", x);  // round-trips exactly
  }
  std::putchar(']');
}

void print_time_or_null(const char* key, double t, double t0) {
  if (t > 0) std::printf(", \"%s\": %.3f", key, t - t0);
  else std::printf(", \"%s\": null", key);
}

// ------------------------------------------------------------------ topics

enum class MsgType { JointState, Float64MultiArray, Clock };

bool parse_type(const std::string& s, MsgType* t) {
  std::string base = s.substr(s.rfind('/') == std::string::npos ? 0 : s.rfind('/') + 1);
  if (base == "JointState") *t = MsgType::JointState;
  else if (base == "Float64MultiArray") *t = MsgType::Float64MultiArray;
  else if (base == "Clock") *t = MsgType::Clock;
  else return false;
  return true;
}

std::string dds_topic_name(const std::string& ros) {
  if (ros.rfind("rt/", 0) == 0) return ros;
  return "rt/" + (ros[0] == '/' ? ros.substr(1) : ros);
}

// The topic table of DESIGN.md: reliable, volatile, keep last 10.
template <class Q>
Q endpoint_qos(Q q) {
  q.reliability().kind = RELIABLE_RELIABILITY_QOS;
  q.durability().kind = VOLATILE_DURABILITY_QOS;
  q.history().kind = KEEP_LAST_HISTORY_QOS;
  q.history().depth = 10;
  return q;
}

struct Sub {
  std::string name;
  MsgType type;
  DataReader* reader = nullptr;
  long samples = 0;
  double matched_at = 0, first_at = 0;
};

// Takes every available sample of s; prints them with --print. Returns how many were valid.
long take_all(Sub& s, bool print) {
  long n = 0;
  SampleInfo info;
  for (;;) {
    ReturnCode_t rc;
    JointState js;
    Float64MultiArray mv;
    Clock ck;
    switch (s.type) {
      case MsgType::JointState: rc = s.reader->take_next_sample(&js, &info); break;
      case MsgType::Float64MultiArray: rc = s.reader->take_next_sample(&mv, &info); break;
      default: rc = s.reader->take_next_sample(&ck, &info); break;
    }
    if (rc != ReturnCode_t::RETCODE_OK) break;
    if (!info.valid_data) continue;
    n++;
    if (s.samples++ == 0) s.first_at = now_s();
    if (!print) continue;
    std::printf("{\"_topic\": ");
    print_string(s.name);
    switch (s.type) {
      case MsgType::JointState:
        std::printf(", \"header\": {\"stamp\": {\"sec\": %d, \"nanosec\": %u}, \"frame_id\": ",
                    js.header().stamp().sec(), js.header().stamp().nanosec());
        print_string(js.header().frame_id());
        std::printf("}, \"name\": [");
        for (size_t i = 0; i < js.name().size(); i++) {
          if (i) std::fputs(", ", stdout);
          print_string(js.name()[i]);
        }
        std::printf("], \"position\": ");
        print_doubles(js.position());
        std::printf(", \"velocity\": ");
        print_doubles(js.velocity());
        std::printf(", \"effort\": ");
        print_doubles(js.effort());
        break;
      case MsgType::Float64MultiArray:
        std::printf(", \"layout\": {\"dim\": [");
        for (size_t i = 0; i < mv.layout().dim().size(); i++) {
          const auto& d = mv.layout().dim()[i];
          if (i) std::fputs(", ", stdout);
          std::printf("{\"label\": ");
          print_string(d.label());
          std::printf(", \"size\": %u, \"stride\": %u}", d.size(), d.stride());
        }
        std::printf("], \"data_offset\": %u}, \"data\": ", mv.layout().data_offset());
        print_doubles(mv.data());
        break;
      default:
        std::printf(", \"clock\": {\"sec\": %d, \"nanosec\": %u}", ck.clock().sec(), ck.clock().nanosec());
    }
    std::printf("}\n");
  }
  if (print && n) std::fflush(stdout);
  return n;
}

// ------------------------------------------------------------------ security (as rcl)

struct Security {
  bool enabled = false;
  std::string enclave, dir;
};

Security resolve_security(const std::string& enclave_arg) {
  Security s;
  const char* enable = std::getenv("ROS_SECURITY_ENABLE");
  if (!enable || std::string(enable) != "true") return s;
  const char* strategy = std::getenv("ROS_SECURITY_STRATEGY");
  bool enforce = strategy && std::string(strategy) == "Enforce";
  const char* ks = std::getenv("ROS_SECURITY_KEYSTORE");
  const char* ov = std::getenv("ROS_SECURITY_ENCLAVE_OVERRIDE");
  s.enclave = (ov && *ov) ? ov : enclave_arg;
  if (!ks || !*ks) {
    if (enforce) die(2, "security: ROS_SECURITY_ENABLE=true and Enforce, but ROS_SECURITY_KEYSTORE is not set");
    std::fprintf(stderr, "secure_peer: security: ROS_SECURITY_KEYSTORE not set: running unsecured\n");
    return s;
  }
  s.dir = std::string(ks) + "/enclaves" + (s.enclave[0] == '/' ? "" : "/") + s.enclave;
  while (s.dir.size() > 1 && s.dir.back() == '/') s.dir.pop_back();
  struct stat st;
  if (stat(s.dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    if (enforce) die(2, "security: enclave " + s.enclave + ": no folder " + s.dir + " (ROS_SECURITY_STRATEGY=Enforce)");
    std::fprintf(stderr, "secure_peer: security: no folder %s: running unsecured\n", s.dir.c_str());
    return s;
  }
  for (const char* f : {"identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem",
                        "governance.p7s", "permissions.p7s"}) {
    std::string p = s.dir + "/" + f;
    FILE* fh = std::fopen(p.c_str(), "r");
    if (!fh) die(2, "security: enclave " + s.enclave + ": cannot read " + p + ": " + std::strerror(errno));
    std::fclose(fh);
  }
  s.enabled = true;
  return s;
}

void add_security(DomainParticipantQos& pq, const Security& s) {
  auto& p = pq.properties().properties();
  auto file = [&](const char* f) { return "file://" + s.dir + "/" + f; };
  p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", file("identity_ca.cert.pem"));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", file("cert.pem"));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", file("key.pem"));
  p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", file("permissions_ca.cert.pem"));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", file("governance.p7s"));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", file("permissions.p7s"));
  p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace

int main(int argc, char** argv) {
  std::string enclave = "/", log_level = "error";
  long count = -1;
  double timeout_s = 60, wait_s = 60, sigma = 0.001, resend_s = 1.0, idle_s = -1;
  bool print = false;
  int i = 1;
  auto num = [&](const char* opt) {
    char* end = nullptr;
    double v = std::strtod(argv[++i], &end);
    if (!end || *end || !std::isfinite(v) || v < 0) die(2, std::string(opt) + ": not a number >= 0: " + argv[i]);
    return v;
  };
  for (; i < argc && argv[i][0] == '-'; i++) {
    std::string a = argv[i];
    if (a == "--print") { print = true; continue; }
    if (a == "-h" || a == "--help" || i + 1 >= argc) usage();
    if (a == "--enclave") enclave = argv[++i];
    else if (a == "--count") count = static_cast<long>(num("--count"));
    else if (a == "--timeout") timeout_s = num("--timeout");
    else if (a == "--idle") idle_s = num("--idle");
    else if (a == "--wait") wait_s = num("--wait");
    else if (a == "--sigma") sigma = num("--sigma");
    else if (a == "--resend") resend_s = num("--resend");
    else if (a == "--log-level") log_level = argv[++i];
    else usage();
  }
  if (i >= argc) usage();
  std::string mode = argv[i++];
  bool plant = mode == "plant";
  if (!plant && mode != "echo") usage();
  if (plant && count < 1) die(2, "plant needs --count N >= 1");
  if (!(sigma > 0)) die(2, "--sigma must be > 0");
  std::vector<Sub> subs;
  if (!plant) {
    for (; i < argc; i++) {
      std::string arg = argv[i];
      size_t colon = arg.rfind(':');
      if (colon == std::string::npos || colon == 0) usage();
      Sub s;
      s.name = dds_topic_name(arg.substr(0, colon));
      if (!parse_type(arg.substr(colon + 1), &s.type)) die(2, "unknown type " + arg.substr(colon + 1));
      subs.push_back(s);
    }
    if (subs.empty()) usage();
  } else if (i < argc) {
    usage();
  }

  // Fast DDS logs to stdout by default: everything goes to stderr here (stdout is the JSON).
  Log::ClearConsumers();
  auto* consumer = new StdoutErrConsumer();
  consumer->stderr_threshold(Log::Kind::Info);
  Log::RegisterConsumer(std::unique_ptr<LogConsumer>(consumer));
  if (log_level == "error") Log::SetVerbosity(Log::Kind::Error);
  else if (log_level == "warning") Log::SetVerbosity(Log::Kind::Warning);
  else if (log_level == "info") Log::SetVerbosity(Log::Kind::Info);
  else die(2, "--log-level: error, warning or info, not " + log_level);

  const char* dom = std::getenv("ROS_DOMAIN_ID");
  long domain = (dom && *dom) ? std::strtol(dom, nullptr, 10) : 0;
  if (domain < 0 || domain > 232) die(2, std::string("ROS_DOMAIN_ID=") + dom + " is outside 0..232");
  Security sec = resolve_security(enclave);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  DomainParticipantQos pq;
  pq.name("secure_peer");
  // UDP on loopback only, no shared memory (run inside the loopback netns all the same).
  pq.transport().use_builtin_transports = false;
  auto udp = std::make_shared<UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.push_back("127.0.0.1");
  pq.transport().user_transports.push_back(udp);
  if (sec.enabled) add_security(pq, sec);
  double t0 = now_s();
  DomainParticipant* pp = DomainParticipantFactory::get_instance()->create_participant(
      static_cast<DomainId_t>(domain), pq);
  if (!pp)
    die(2, "cannot create the participant (enclave " + (sec.enabled ? sec.enclave : std::string("none")) +
               "); --log-level warning shows Fast DDS's reason");
  double created = now_s();
  if (sec.enabled) std::fprintf(stderr, "secure_peer: security: enclave %s (%s)\n", sec.enclave.c_str(), sec.dir.c_str());
  else std::fprintf(stderr, "secure_peer: security off\n");

  TypeSupport ts_js(new sensor_msgs::msg::dds_::JointState_PubSubType());
  TypeSupport ts_mv(new std_msgs::msg::dds_::Float64MultiArray_PubSubType());
  TypeSupport ts_ck(new rosgraph_msgs::msg::dds_::Clock_PubSubType());
  ts_js.register_type(pp);
  ts_mv.register_type(pp);
  ts_ck.register_type(pp);
  auto type_name = [&](MsgType t) {
    return t == MsgType::JointState ? ts_js.get_type_name()
           : t == MsgType::Float64MultiArray ? ts_mv.get_type_name() : ts_ck.get_type_name();
  };
  Subscriber* subscriber = pp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
  auto make_reader = [&](const std::string& name, MsgType t) {
    Topic* topic = pp->create_topic(name, type_name(t), TOPIC_QOS_DEFAULT);
    DataReader* r = topic ? subscriber->create_datareader(topic, endpoint_qos(DATAREADER_QOS_DEFAULT)) : nullptr;
    if (!r) die(2, "cannot create a reader of " + name + " (not granted by the enclave's permissions?)");
    return r;
  };
  auto matched = [](DataReader* r) {
    SubscriptionMatchedStatus st;
    r->get_subscription_matched_status(st);
    return st.current_count;
  };

  int rc = 0;
  if (!plant) {
    for (auto& s : subs) s.reader = make_reader(s.name, s.type);
    std::fprintf(stderr, "secure_peer: listening\n");
    double wait_end = now_s() + wait_s, end = -1, last_sample = 0;
    bool all_matched = false, went_idle = false;
    while (!stop_requested) {
      double t = now_s();
      all_matched = true;
      for (auto& s : subs) {
        if (s.matched_at == 0 && matched(s.reader) > 0) {
          s.matched_at = t;
          std::fprintf(stderr, "secure_peer: %s matched a writer after %.3f s\n", s.name.c_str(), t - t0);
        }
        all_matched = all_matched && s.matched_at > 0;
      }
      if (end < 0) {
        if (all_matched) end = t + timeout_s;
        else if (t > wait_end) break;
      }
      if (end > 0 && t > end) break;
      bool done = count > 0;
      for (auto& s : subs) done = done && s.samples >= count;
      if (done) break;
      if (idle_s >= 0 && last_sample > 0 && t - last_sample > idle_s) {
        went_idle = true;
        break;
      }
      long got = 0;
      for (auto& s : subs) got += take_all(s, print);
      if (got) last_sample = now_s();
      else std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    bool reached = count > 0;
    for (auto& s : subs) reached = reached && s.samples >= count;
    if (!all_matched) {
      for (auto& s : subs)
        if (s.matched_at == 0)
          std::fprintf(stderr, "secure_peer: echo: no writer of %s matched within %.1f s\n", s.name.c_str(), wait_s);
      rc = 1;
    } else if (count > 0 && !reached && !stop_requested && !went_idle) {
      std::fprintf(stderr, "secure_peer: echo: timeout: fewer than %ld samples on some topic within %.1f s\n", count,
                   timeout_s);
      rc = 1;
    }
    std::printf("{\"mode\": \"echo\", \"secured\": %s, \"enclave\": ", sec.enabled ? "true" : "false");
    print_string(sec.enabled ? sec.enclave : "");
    std::printf(", \"participant_s\": %.3f, \"topics\": {", created - t0);
    for (size_t k = 0; k < subs.size(); k++) {
      if (k) std::printf(", ");
      print_string(subs[k].name);
      std::printf(": {\"samples\": %ld", subs[k].samples);
      print_time_or_null("matched_s", subs[k].matched_at, t0);
      print_time_or_null("first_sample_s", subs[k].first_at, t0);
      std::printf("}");
    }
    std::printf("}, \"ended\": \"%s\", \"elapsed_s\": %.3f}\n",
                reached ? "count" : went_idle ? "idle" : stop_requested ? "signal" : "timeout", now_s() - t0);
  } else {
    // A lockstep plant holding the arm still at q = [0, pi/2]: sample k (stamp k*sigma) is sent
    // once the answer to sample k-1 has come; an unanswered sample is sent again (same stamp,
    // which the controller answers again with the same command).
    Publisher* publisher = pp->create_publisher(PUBLISHER_QOS_DEFAULT);
    Topic* tjs = pp->create_topic("rt/joint_states", ts_js.get_type_name(), TOPIC_QOS_DEFAULT);
    DataWriter* w = tjs ? publisher->create_datawriter(tjs, endpoint_qos(DATAWRITER_QOS_DEFAULT)) : nullptr;
    if (!w) die(2, "cannot create a writer of rt/joint_states (not granted by the enclave's permissions?)");
    Sub answers;
    answers.name = "rt/motor_voltages";
    answers.type = MsgType::Float64MultiArray;
    answers.reader = make_reader(answers.name, answers.type);
    double wait_end = now_s() + wait_s, matched_at = 0;
    while (!stop_requested && now_s() < wait_end) {
      PublicationMatchedStatus st;
      w->get_publication_matched_status(st);
      if (st.current_count > 0 && matched(answers.reader) > 0) {
        matched_at = now_s();
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    long sent = 0, answered = 0, resent = 0;
    if (matched_at == 0) {
      if (!stop_requested) {
        std::fprintf(stderr, "secure_peer: plant: no /joint_states reader and /motor_voltages writer matched within %.1f s\n",
                     wait_s);
        rc = 1;
      }
    } else {
      std::fprintf(stderr, "secure_peer: plant: matched after %.3f s\n", matched_at - t0);
      double end = now_s() + timeout_s;
      JointState m;
      m.name({"joint1", "joint2"});
      m.position({0.0, M_PI / 2});
      m.velocity({0.0, 0.0});
      for (long k = 0; k < count && !stop_requested && now_s() < end; k++) {
        auto stamp = static_cast<int64_t>(std::llround(static_cast<double>(k) * sigma * 1e9));
        m.header().stamp().sec(static_cast<int32_t>(stamp / 1000000000));
        m.header().stamp().nanosec(static_cast<uint32_t>(stamp % 1000000000));
        bool got = false;
        for (int attempt = 0; !got && !stop_requested && now_s() < end; attempt++) {
          if (!w->write(&m)) std::fprintf(stderr, "secure_peer: plant: write of sample %ld failed\n", k);
          else if (attempt == 0) sent++;
          else resent++;
          double give_up = now_s() + resend_s;
          while (!got && !stop_requested && now_s() < give_up) {
            got = take_all(answers, print) > 0;
            if (!got) std::this_thread::sleep_for(std::chrono::microseconds(200));
          }
        }
        if (got) answered++;
      }
      if (answered < count && !stop_requested) {
        std::fprintf(stderr, "secure_peer: plant: timeout: %ld of %ld samples answered within %.1f s\n", answered, count,
                     timeout_s);
        rc = 1;
      }
    }
    std::printf("{\"mode\": \"plant\", \"secured\": %s, \"enclave\": ", sec.enabled ? "true" : "false");
    print_string(sec.enabled ? sec.enclave : "");
    std::printf(", \"participant_s\": %.3f", created - t0);
    print_time_or_null("matched_s", matched_at, t0);
    print_time_or_null("first_answer_s", answers.first_at, t0);
    std::printf(", \"sent\": %ld, \"resent\": %ld, \"answered\": %ld, \"answers\": %ld, \"elapsed_s\": %.3f}\n", sent,
                resent, answered, answers.samples, now_s() - t0);
  }
  std::fflush(stdout);
  pp->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(pp);
  Log::Flush();
  return rc;
}
