// rfdi_cyclone: an outside reader and writer of rfdi's topics, in C over Eclipse Cyclone DDS. Its
// types are generated at build time by Cyclone's idlc from the same idl/rfdi.idl the services'
// Fast DDS code comes from; it shares no other code with rfdi, so what it reads is a second,
// independent path to the data the recorder records (tests/system/outside_test.cc compares them).
//
//   rfdi_cyclone state  --domain N [--count N] [--timeout S]
//       reads N samples of rfdi/plant/state (1000 by default) and prints each as a JSON line:
//       {"k":..,"t":..,"q":[..],"dq":[..],"tau_applied":[..],"braked":[..]}
//   rfdi_cyclone alerts --domain N [--writers N] [--expect N] [--follow] [--timeout S]
//       joins as a late joiner and prints every alert the publishers hold (rfdi/supervisor/alert
//       is transient-local), one JSON line per alert, then exits: once N publishers (3, the
//       supervisor, the controller and the plant) have matched and 0.5 s passed without news,
//       or after 2 s of quiet with fewer; --expect N: not before N alerts came. --follow: every
//       sample as it comes (updates too) until the publishers are gone or the timeout.
//   rfdi_cyclone ack    --domain N --id ID [--who NAME] [--timeout S]
//       acknowledges alert ID on rfdi/operator/ack as `rfdi ack` does and waits until the
//       supervisor republishes it acknowledged; prints that alert.
//
// Every wait is bounded by --timeout (10 s by default). Exit status: 0 done; 1 nothing (or not
// all of it) came in time, the message on stderr says what; 2 bad arguments. Messages go to
// stderr, prefixed "rfdi_cyclone:"; stdout carries only JSON lines. Enumerations are printed by
// their IDL names (CRITICAL, FREE_SWINGING, ...), as the wire has them.
//
// QoS: that of the rfdi profiles these endpoints meet (deploy/dds/local.xml): the state stream
// reliable and volatile (stream_reader); alerts and acknowledgements reliable and
// transient-local, the last sample of each instance (event_reader, event_writer). A reader that
// asked for more than the writers offer (transient-local from a volatile writer, say) would not
// match and would read nothing.
#define _POSIX_C_SOURCE 200809L  // clock_gettime under -std=c11

#include <errno.h>
#include <inttypes.h>
#include <signal.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "rfdi.h"

#define TOPIC_STATE "rfdi/plant/state"
#define TOPIC_ALERT "rfdi/supervisor/alert"
#define TOPIC_ACK "rfdi/operator/ack"
#define MAX_TAKE 256
#define MAX_ALERTS 100000  // the alert topic's max_instances in the rfdi profiles

static volatile sig_atomic_t g_stop = 0;
static void on_signal(int sig) {
  (void)sig;
  g_stop = 1;
}

// --- arguments --------------------------------------------------------------------------------

typedef enum { MODE_STATE, MODE_ALERTS, MODE_ACK } Mode;

typedef struct {
  Mode mode;
  int domain;
  bool have_domain;
  long count;
  int writers;
  long expect;
  bool follow;
  double timeout_s;
  uint64_t id;
  bool have_id;
  const char* who;
} Args;

static int usage(const char* why) {
  fprintf(stderr,
          "rfdi_cyclone: %s\n"
          "usage: rfdi_cyclone state  --domain N [--count N] [--timeout S]\n"
          "       rfdi_cyclone alerts --domain N [--writers N] [--expect N] [--follow] [--timeout S]\n"
          "       rfdi_cyclone ack    --domain N --id ID [--who NAME] [--timeout S]\n",
          why);
  return 2;
}

// A whole-string integer in [lo, hi]; false on anything else.
static bool parse_long(const char* s, long lo, long hi, long* out) {
  char* end = NULL;
  errno = 0;
  const long v = strtol(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0' || v < lo || v > hi) return false;
  *out = v;
  return true;
}

static bool parse_u64(const char* s, uint64_t* out) {
  char* end = NULL;
  errno = 0;
  if (*s == '-' || *s == '\0') return false;
  const unsigned long long v = strtoull(s, &end, 10);
  if (errno != 0 || *end != '\0') return false;
  *out = v;
  return true;
}

static bool parse_seconds(const char* s, double* out) {
  char* end = NULL;
  errno = 0;
  const double v = strtod(s, &end);
  if (errno != 0 || end == s || *end != '\0' || !(v > 0 && v <= 3600)) return false;
  *out = v;
  return true;
}

// Returns 0, or the exit status of a usage error (its message printed).
static int parse_args(int argc, char** argv, Args* a) {
  memset(a, 0, sizeof *a);
  a->count = 1000;
  a->writers = 3;
  a->timeout_s = 10;
  a->who = "cyclone";
  if (argc < 2) return usage("no mode given (state, alerts or ack)");
  if (strcmp(argv[1], "state") == 0) {
    a->mode = MODE_STATE;
  } else if (strcmp(argv[1], "alerts") == 0) {
    a->mode = MODE_ALERTS;
  } else if (strcmp(argv[1], "ack") == 0) {
    a->mode = MODE_ACK;
  } else {
    static char why[160];
    snprintf(why, sizeof why, "unknown mode \"%.100s\" (expected state, alerts or ack)", argv[1]);
    return usage(why);
  }
  static char why[200];
  for (int i = 2; i < argc; ++i) {
    const char* flag = argv[i];
    if (strcmp(flag, "--follow") == 0 && a->mode == MODE_ALERTS) {
      a->follow = true;
      continue;
    }
    if (i + 1 >= argc) {
      snprintf(why, sizeof why, "%.60s: a value expected", flag);
      return usage(why);
    }
    const char* v = argv[++i];
    long n = 0;
    bool ok = true;
    if (strcmp(flag, "--domain") == 0) {
      // 232: the highest domain whose UDP ports (7400 + 250 * domain + ...) fit in 16 bits.
      ok = parse_long(v, 0, 232, &n);
      a->domain = (int)n;
      a->have_domain = ok;
    } else if (strcmp(flag, "--timeout") == 0) {
      ok = parse_seconds(v, &a->timeout_s);
    } else if (strcmp(flag, "--count") == 0 && a->mode == MODE_STATE) {
      ok = parse_long(v, 1, 100000000, &a->count);
    } else if (strcmp(flag, "--writers") == 0 && a->mode == MODE_ALERTS) {
      ok = parse_long(v, 1, 1000, &n);
      a->writers = (int)n;
    } else if (strcmp(flag, "--expect") == 0 && a->mode == MODE_ALERTS) {
      ok = parse_long(v, 1, MAX_ALERTS, &a->expect);
    } else if (strcmp(flag, "--id") == 0 && a->mode == MODE_ACK) {
      ok = parse_u64(v, &a->id) && a->id > 0;
      a->have_id = ok;
    } else if (strcmp(flag, "--who") == 0 && a->mode == MODE_ACK) {
      // The IDL's bound (string<63>), and no empty name: the supervisor would say "operator".
      ok = v[0] != '\0' && strlen(v) <= 63;
      a->who = v;
    } else {
      snprintf(why, sizeof why, "unknown flag \"%.60s\" for mode %s", flag, argv[1]);
      return usage(why);
    }
    if (!ok) {
      snprintf(why, sizeof why, "%s \"%.60s\": not a valid value", flag, v);
      return usage(why);
    }
  }
  if (!a->have_domain) return usage("--domain N is required");
  if (a->mode == MODE_ACK && !a->have_id) return usage("--id ID (an alert id, > 0) is required");
  return 0;
}

// --- time and JSON ------------------------------------------------------------------------------

static double mono_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

// A JSON string: quotes, backslashes and control characters escaped; UTF-8 passed through.
static void put_string(const char* s) {
  putchar('"');
  for (const unsigned char* p = (const unsigned char*)s; *p != '\0'; ++p) {
    if (*p == '"' || *p == '\\') {
      printf("\\%c", *p);
    } else if (*p < 0x20) {
      printf("\\u%04x", *p);
    } else {
      putchar(*p);
    }
  }
  putchar('"');
}

// Doubles with 17 significant digits: the value on the wire, exactly.
static void put_doubles(const dds_sequence_double* s) {
  putchar('[');
  for (uint32_t i = 0; i < s->_length; ++i) printf("%s%.17g", i ? "," : "", s->_buffer[i]);
  putchar(']');
}

static void put_bools(const dds_sequence_bool* s) {
  putchar('[');
  for (uint32_t i = 0; i < s->_length; ++i) printf("%s%s", i ? "," : "", s->_buffer[i] ? "true" : "false");
  putchar(']');
}

// The IDL's enumerators by value; a value outside the IDL's list is printed as a number.
static void put_enum(const char* const* names, size_t n, int v) {
  if (v >= 0 && (size_t)v < n) {
    put_string(names[v]);
  } else {
    printf("%d", v);
  }
}
static const char* const kSeverity[] = {"INFO", "WARNING", "CRITICAL"};
static const char* const kFaultClass[] = {"NO_FAULT", "FREE_SWINGING", "LOCKED", "RAMP",
                                          "SATURATED", "UNKNOWN", "UNDETERMINED"};
static const char* const kResponse[] = {"NO_ACTION",        "BRAKE_HOLD",      "CUT_BRAKE_STOP",
                                        "DERATE",           "CONTINUE_HEALTHY", "CONTROLLED_STOP",
                                        "SAFE_STOP",        "RELEASE_WATCH",   "RELEASE_PROBE"};
#define COUNT(a) (sizeof(a) / sizeof((a)[0]))

static void put_state(const rfdi_msg_JointState* m) {
  printf("{\"k\":%" PRId64 ",\"t\":%.17g,\"q\":", m->k, m->t);
  put_doubles(&m->q);
  fputs(",\"dq\":", stdout);
  put_doubles(&m->dq);
  fputs(",\"tau_applied\":", stdout);
  put_doubles(&m->tau_applied);
  fputs(",\"braked\":", stdout);
  put_bools(&m->braked);
  puts("}");
}

// An alert with its times: when its writer wrote it (the source timestamp) and when it came
// here (received_ns), both CLOCK_REALTIME in ns, and how long after this program's participant
// was created it came.
static void put_alert(const rfdi_msg_Alert* a, const dds_sample_info_t* info, dds_time_t received_ns,
                      double since_start_s) {
  printf("{\"id\":%" PRIu64 ",\"severity\":", a->id);
  put_enum(kSeverity, COUNT(kSeverity), (int)a->severity);
  printf(",\"joint\":%u,\"cls\":", (unsigned)a->joint);
  put_enum(kFaultClass, COUNT(kFaultClass), (int)a->cls);
  printf(",\"k\":%" PRId64 ",\"t\":%.17g,\"text\":", a->k, a->t);
  put_string(a->text);
  fputs(",\"response\":", stdout);
  put_enum(kResponse, COUNT(kResponse), (int)a->response);
  printf(",\"applied\":%s,\"acknowledged\":%s,\"acknowledged_by\":", a->applied ? "true" : "false",
         a->acknowledged ? "true" : "false");
  put_string(a->acknowledged_by);
  fputs(",\"source\":", stdout);
  put_string(a->source);
  printf(",\"response_index\":%" PRId32 ",\"response_joint\":%u,\"response_apply_step\":%" PRId64
         ",\"response_time_scale\":%.17g,\"response_provisional\":%s",
         a->response_index, (unsigned)a->response_joint, a->response_apply_step,
         a->response_time_scale, a->response_provisional ? "true" : "false");
  printf(",\"written_ns\":%" PRId64 ",\"received_ns\":%" PRId64 ",\"received_after_s\":%.6f}\n",
         info->source_timestamp, received_ns, since_start_s);
}

// --- DDS ----------------------------------------------------------------------------------------

// Reliable, as every rfdi topic but the heartbeats; volatile or transient-local; the last `depth`
// samples of each instance.
static dds_qos_t* qos(dds_durability_kind_t durability, int32_t depth) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(q, durability);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  return q;
}

static bool check(dds_entity_t e, const char* what) {
  if (e >= 0) return true;
  fprintf(stderr, "rfdi_cyclone: cannot create %s: %s\n", what, dds_strretcode(e));
  return false;
}

typedef struct {
  dds_entity_t participant, waitset;
} Session;

// The participant and a wait set; watch() adds an endpoint's statuses to what wakes it.
static bool open_session(int domain, Session* s) {
  s->participant = dds_create_participant((dds_domainid_t)domain, NULL, NULL);
  if (!check(s->participant, "the participant")) return false;
  s->waitset = dds_create_waitset(s->participant);
  return check(s->waitset, "a wait set");
}

static bool watch(Session* s, dds_entity_t e, uint32_t mask) {
  if (dds_set_status_mask(e, mask) < 0 || dds_waitset_attach(s->waitset, e, e) < 0) {
    fprintf(stderr, "rfdi_cyclone: cannot watch an endpoint\n");
    return false;
  }
  return true;
}

// Blocks until something watched happened or 50 ms passed (so that the deadlines are checked).
// Each loop resets what it watches (take resets DATA_AVAILABLE, reading a matched status resets
// it), so a status once set does not keep waking the wait set.
static void wait_a_little(const Session* s) { dds_waitset_wait(s->waitset, NULL, 0, DDS_MSECS(50)); }

static int32_t matched_writers(dds_entity_t reader) {
  dds_subscription_matched_status_t st;
  return dds_get_subscription_matched_status(reader, &st) < 0 ? 0 : (int32_t)st.current_count;
}

static int32_t matched_readers(dds_entity_t writer) {
  dds_publication_matched_status_t st;
  return dds_get_publication_matched_status(writer, &st) < 0 ? 0 : (int32_t)st.current_count;
}

static dds_entity_t make_reader(const Session* s, const dds_topic_descriptor_t* type,
                                const char* name, dds_durability_kind_t durability, int32_t depth) {
  const dds_entity_t topic = dds_create_topic(s->participant, type, name, NULL, NULL);
  if (!check(topic, name)) return topic;
  dds_qos_t* q = qos(durability, depth);
  const dds_entity_t r = dds_create_reader(s->participant, topic, q, NULL);
  dds_delete_qos(q);
  check(r, "a reader");
  return r;
}

// --- modes --------------------------------------------------------------------------------------

static int read_states(const Args* a, Session* s) {
  // The stream_reader profile: 1 s of the 1 kHz stream may wait here.
  const dds_entity_t r =
      make_reader(s, &rfdi_msg_JointState_desc, TOPIC_STATE, DDS_DURABILITY_VOLATILE, 1000);
  if (r < 0 || !watch(s, r, DDS_DATA_AVAILABLE_STATUS | DDS_SUBSCRIPTION_MATCHED_STATUS)) return 1;
  const double start = mono_s(), until = start + a->timeout_s;
  double matched_at = -1, first_at = -1;
  long n = 0;
  int64_t first_k = 0, last_k = 0;
  void* samples[MAX_TAKE];
  dds_sample_info_t infos[MAX_TAKE];
  while (n < a->count && !g_stop && mono_s() < until) {
    wait_a_little(s);
    const int32_t writers = matched_writers(r);
    if (matched_at < 0 && writers > 0) matched_at = mono_s();
    samples[0] = NULL;  // loaned from the reader
    const dds_return_t got = dds_take(r, samples, infos, MAX_TAKE, MAX_TAKE);
    for (dds_return_t i = 0; i < got && n < a->count; ++i) {
      if (!infos[i].valid_data) continue;
      const rfdi_msg_JointState* m = samples[i];
      if (n == 0) {
        first_k = m->k;
        first_at = mono_s();
      }
      last_k = m->k;
      put_state(m);
      ++n;
    }
    if (got > 0) dds_return_loan(r, samples, got);
  }
  fflush(stdout);
  if (n < a->count) {
    fprintf(stderr, "rfdi_cyclone: %ld of %ld samples of %s on domain %d within %.1f s (%s)\n", n,
            a->count, TOPIC_STATE, a->domain, a->timeout_s,
            matched_at < 0 ? "no writer matched: is a plant running?" : "the plant stopped writing or left");
    return 1;
  }
  fprintf(stderr,
          "rfdi_cyclone: %ld samples of %s, k %" PRId64 "..%" PRId64
          "; writer matched %.0f ms after start, first sample %.0f ms after start\n",
          n, TOPIC_STATE, first_k, last_k, 1e3 * (matched_at - start), 1e3 * (first_at - start));
  return 0;
}

typedef struct {
  rfdi_msg_Alert alert;
  dds_sample_info_t info;
  dds_time_t received_ns;
  double at;  // s after start
} Seen;

static int read_alerts(const Args* a, Session* s) {
  // The event_reader profile: transient-local, one sample per alert id.
  const dds_entity_t r =
      make_reader(s, &rfdi_msg_Alert_desc, TOPIC_ALERT, DDS_DURABILITY_TRANSIENT_LOCAL, 1);
  if (r < 0 || !watch(s, r, DDS_DATA_AVAILABLE_STATUS | DDS_SUBSCRIPTION_MATCHED_STATUS)) return 1;
  const double start = mono_s(), until = start + a->timeout_s;
  double matched_at = -1, last_news = start, last_alert_at = -1;
  int32_t matched = 0, most = 0;
  // Without --follow, the latest sample of each id (what the publishers hold; an update within
  // the wait replaces the first), printed at the end in the order the ids came.
  Seen* seen = NULL;
  long cap = 0;
  long n = 0;
  void* samples[MAX_TAKE];
  dds_sample_info_t infos[MAX_TAKE];
  bool done = false;
  while (!done && !g_stop && mono_s() < until) {
    wait_a_little(s);
    const double now = mono_s();
    samples[0] = NULL;
    const dds_return_t got = dds_take(r, samples, infos, MAX_TAKE, MAX_TAKE);
    for (dds_return_t i = 0; i < got; ++i) {
      if (!infos[i].valid_data) continue;
      const rfdi_msg_Alert* m = samples[i];
      last_news = now;
      if (a->follow) {
        put_alert(m, &infos[i], dds_time(), now - start);
        continue;
      }
      // A linear search: a run raises tens of alerts, not thousands.
      long j = 0;
      while (j < n && seen[j].alert.id != m->id) ++j;
      if (j == n) {
        if (n == cap) {
          if (cap == MAX_ALERTS) continue;  // more ids than rfdi's writers keep: not shown
          cap = cap == 0 ? 64 : cap * 2 > MAX_ALERTS ? MAX_ALERTS : cap * 2;
          Seen* more = realloc(seen, (size_t)cap * sizeof *seen);
          if (more == NULL) {
            fprintf(stderr, "rfdi_cyclone: out of memory after %ld alerts\n", n);
            break;
          }
          seen = more;
        }
        ++n;
        last_alert_at = now;
      }
      seen[j].alert = *m;  // fixed-size strings only: a plain copy is a deep one
      seen[j].info = infos[i];
      seen[j].received_ns = dds_time();
      seen[j].at = now;
    }
    if (got > 0) dds_return_loan(r, samples, got);
    const int32_t m = matched_writers(r);
    if (m != matched) {
      matched = m;
      last_news = now;
      if (m > most) most = m;
      if (matched_at < 0 && m > 0) matched_at = now;
    }
    if (a->follow) {
      done = most > 0 && matched == 0;  // the system is gone
      continue;
    }
    // The history the publishers hold: every publisher of a whole system matched and 0.5 s
    // without news, or 2 s of quiet with fewer (one of them is gone); at least --expect alerts.
    const double quiet = now - last_news;
    done = matched_at >= 0 && n >= a->expect && ((matched >= a->writers && quiet > 0.5) || quiet > 2);
  }
  if (!a->follow) {
    for (long j = 0; j < n; ++j) put_alert(&seen[j].alert, &seen[j].info, seen[j].received_ns, seen[j].at - start);
  }
  free(seen);
  fflush(stdout);
  if (matched_at < 0) {
    fprintf(stderr, "rfdi_cyclone: no publisher of %s on domain %d within %.1f s\n", TOPIC_ALERT,
            a->domain, a->timeout_s);
    return 1;
  }
  if (!a->follow && n < a->expect) {
    fprintf(stderr, "rfdi_cyclone: %ld alerts on domain %d within %.1f s, %ld expected\n", n,
            a->domain, a->timeout_s, a->expect);
    return 1;
  }
  if (!a->follow) {
    fprintf(stderr,
            "rfdi_cyclone: %ld alerts from %d publishers; first publisher matched %.0f ms after "
            "start, last new alert %.0f ms after start\n",
            n, most, 1e3 * (matched_at - start), last_alert_at < 0 ? 0.0 : 1e3 * (last_alert_at - start));
  }
  return 0;
}

static int acknowledge(const Args* a, Session* s) {
  const dds_entity_t r =
      make_reader(s, &rfdi_msg_Alert_desc, TOPIC_ALERT, DDS_DURABILITY_TRANSIENT_LOCAL, 1);
  if (r < 0 || !watch(s, r, DDS_DATA_AVAILABLE_STATUS)) return 1;
  // The event_writer profile: transient-local, so a supervisor that matches a moment after the
  // write still gets it.
  const dds_entity_t topic = dds_create_topic(s->participant, &rfdi_msg_AlertAck_desc, TOPIC_ACK, NULL, NULL);
  if (!check(topic, TOPIC_ACK)) return 1;
  dds_qos_t* q = qos(DDS_DURABILITY_TRANSIENT_LOCAL, 1);
  const dds_entity_t w = dds_create_writer(s->participant, topic, q, NULL);
  dds_delete_qos(q);
  if (!check(w, "a writer") || !watch(s, w, DDS_PUBLICATION_MATCHED_STATUS)) return 1;
  rfdi_msg_AlertAck ack;
  memset(&ack, 0, sizeof ack);
  ack.id = a->id;
  snprintf(ack.who, sizeof ack.who, "%s", a->who);
  const double start = mono_s(), until = start + a->timeout_s;
  double sent_at = -1;
  bool exists = false;
  void* samples[MAX_TAKE];
  dds_sample_info_t infos[MAX_TAKE];
  while (!g_stop && mono_s() < until) {
    wait_a_little(s);
    samples[0] = NULL;
    const dds_return_t got = dds_take(r, samples, infos, MAX_TAKE, MAX_TAKE);
    int confirmed = -1;
    for (dds_return_t i = 0; i < got; ++i) {
      const rfdi_msg_Alert* m = samples[i];
      if (!infos[i].valid_data || m->id != a->id) continue;
      exists = true;
      if (m->acknowledged) confirmed = (int)i;
    }
    if (confirmed >= 0) {
      put_alert(samples[confirmed], &infos[confirmed], dds_time(), mono_s() - start);
      fflush(stdout);
      // Acknowledged before this ack went out (by someone else): said so, as the supervisor
      // republishes an alert once, when first acknowledged.
      const char* by = ((const rfdi_msg_Alert*)samples[confirmed])->acknowledged_by;
      if (sent_at < 0) {
        fprintf(stderr, "rfdi_cyclone: alert %" PRIu64 " was already acknowledged by %s\n", a->id, by);
      } else {
        fprintf(stderr, "rfdi_cyclone: alert %" PRIu64 " acknowledged by %s, confirmed %.0f ms after the ack\n",
                a->id, by, 1e3 * (mono_s() - sent_at));
      }
      dds_return_loan(r, samples, got);
      return 0;
    }
    if (got > 0) dds_return_loan(r, samples, got);
    const int32_t readers = matched_readers(w);
    if (sent_at < 0 && readers > 0) {
      const dds_return_t rc = dds_write(w, &ack);
      if (rc < 0) {
        fprintf(stderr, "rfdi_cyclone: cannot write the acknowledgement: %s\n", dds_strretcode(rc));
        return 1;
      }
      sent_at = mono_s();
    }
  }
  fprintf(stderr, "rfdi_cyclone: alert %" PRIu64 " %s within %.1f s\n", a->id,
          sent_at < 0 ? "not acknowledged: no supervisor (no reader of " TOPIC_ACK ") on this domain"
          : exists    ? "not confirmed acknowledged by the supervisor"
                      : "not found (no such alert on this domain)",
          a->timeout_s);
  return 1;
}

int main(int argc, char** argv) {
  Args a;
  const int bad = parse_args(argc, argv, &a);
  if (bad != 0) return bad;
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  Session s;
  int status = 1;
  if (open_session(a.domain, &s)) {
    switch (a.mode) {
      case MODE_STATE: status = read_states(&a, &s); break;
      case MODE_ALERTS: status = read_alerts(&a, &s); break;
      case MODE_ACK: status = acknowledge(&a, &s); break;
    }
  }
  // Deleting the participant deletes everything it made and tells the others it left.
  if (s.participant > 0) dds_delete(s.participant);
  return status;
}
