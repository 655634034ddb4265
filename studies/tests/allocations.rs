//! A study's run keeps nothing per sample on the study's side and allocates the same number of
//! times whatever its length: the allocations of a run do not grow with its samples.
//! (`offline::run`'s summary reserves its per-sample rows once, in one allocation.)

use rodr_study::{grid, run, study_file};

fn allocations(duration_s: f64) -> (u64, u64, Vec<String>) {
    // The lag-aware RTOMNDR: the paper-faithful one chatters from the first second, so a longer
    // run would add the one allocation of its `chattering` reason.
    let text = format!(
        "axes: {{controller: [rodr, rtomndr, pd], lag_model: [armature], duration_s: {duration_s}}}"
    );
    let study = study_file::parse(&text, "alloc").expect("a valid study");
    let jobs = run::jobs(grid::expand(&study), &study).expect("valid jobs");
    let mut statuses = Vec::new();
    let info = allocation_counter::measure(|| {
        for j in &jobs {
            statuses.push(run::run_one(j).status);
        }
    });
    assert_eq!(statuses.len(), 3);
    let names = statuses.iter().map(|s| s.name().to_string()).collect();
    (info.count_total, info.bytes_total, names)
}

#[test]
fn allocations_per_run_do_not_grow_with_the_number_of_samples() {
    let (short_count, short_bytes, short_statuses) = allocations(1.0);
    let (long_count, long_bytes, long_statuses) = allocations(4.0);
    // A status's reason is one allocation: the same statuses, or the counts cannot compare.
    assert_eq!(short_statuses, long_statuses);
    assert_eq!(
        short_count, long_count,
        "4000 more samples per run allocated more often"
    );
    // The bytes grow by the summary's one reserved row per sample (40 B), nothing else.
    let per_sample = (long_bytes - short_bytes) as f64 / (3.0 * 3000.0);
    assert!(per_sample <= 64.0, "{per_sample} B per extra sample");
}
