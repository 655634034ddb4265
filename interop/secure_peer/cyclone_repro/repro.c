/* Minimal reproducer: a secured Cyclone DDS 0.10 participant (its <Security> from CYCLONEDDS_URI)
   on domain ROS_DOMAIN_ID that waits to discover the writers of the secured rodr nodes. Remote
   writers reach the builtin DCPSPublication topic only after the authentication handshake and the
   (encrypted) SEDP exchange, so discovering rt/joint_states and rt/motor_voltages means the
   handshake with the plant and the controller worked.
   Exit 0: both discovered; 1: not within ARGV[1] s (default 15); 2: no participant. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "dds/dds.h"

int main(int argc, char **argv) {
  double limit = argc > 1 ? atof(argv[1]) : 15.0;
  const char *d = getenv("ROS_DOMAIN_ID");
  dds_entity_t pp = dds_create_participant(d ? (dds_domainid_t)atoi(d) : 0, NULL, NULL);
  if (pp < 0) { fprintf(stderr, "repro: no participant: %s\n", dds_strretcode(pp)); return 2; }
  dds_entity_t rd = dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, NULL, NULL);
  int js = 0, mv = 0;
  dds_time_t t0 = dds_time();
  while (!(js && mv) && (double)(dds_time() - t0) / 1e9 < limit) {
    void *ptrs[16] = {NULL};
    dds_sample_info_t infos[16];
    int32_t n = dds_take(rd, ptrs, infos, 16, 16);
    for (int32_t i = 0; i < n; i++) {
      if (!infos[i].valid_data) continue;
      const dds_builtintopic_endpoint_t *ep = ptrs[i];
      printf("repro: %.3f s: discovered a writer of %s (%s)\n", (double)(dds_time() - t0) / 1e9, ep->topic_name, ep->type_name);
      if (strcmp(ep->topic_name, "rt/joint_states") == 0) js = 1;
      if (strcmp(ep->topic_name, "rt/motor_voltages") == 0) mv = 1;
    }
    if (n > 0) dds_return_loan(rd, ptrs, n);
    dds_sleepfor(DDS_MSECS(20));
  }
  printf("repro: rt/joint_states (plant) %s, rt/motor_voltages (controller) %s after %.1f s\n",
         js ? "DISCOVERED" : "not discovered", mv ? "DISCOVERED" : "not discovered", (double)(dds_time() - t0) / 1e9);
  dds_delete(pp);
  return js && mv ? 0 : 1;
}
