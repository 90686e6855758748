//! Running a study's cases longest first: a shared queue in decreasing estimated cost that
//! every worker thread pulls from, the list scheduling of Graham 1969 in its
//! longest-processing-time order (LPT). With rayon's split-in-halves `par_iter` the costliest
//! case of the cylinder wake started only after a cheaper one on the same thread, and the
//! study ended with one thread on that case alone; taken first, it runs while the other
//! thread clears the rest. The order in which cases start changes nothing in their results
//! (each case is independent, and they are returned in input order), so results stay
//! independent of the thread count.
//!
//! Entry point: [`longest_first`].

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// `run(item)` for every item, started in decreasing `cost` (ties in input order) by
/// `rayon::current_num_threads()` workers that each take the next item when they finish
/// one; the results come back in input order. A worker that runs out of items helps the
/// others' nested rayon work.
pub fn longest_first<T: Sync, R: Send>(
    items: &[T],
    cost: impl Fn(&T) -> f64,
    run: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let costs: Vec<f64> = items.iter().map(cost).collect();
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    let workers = rayon::current_num_threads().min(items.len());
    rayon::scope(|s| {
        for _ in 0..workers {
            s.spawn(|_| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&i) = order.get(k) else { break };
                    let r = run(&items[i]);
                    *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every item was run")
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_worker_starts_the_costliest_first_and_results_keep_input_order() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let started = Mutex::new(Vec::new());
        let costs = [1.0, 5.0, 3.0, 5.0, 0.0];
        let out = pool.install(|| {
            longest_first(
                &[0usize, 1, 2, 3, 4],
                |&i| costs[i],
                |&i| {
                    started.lock().unwrap().push(i);
                    10 * i
                },
            )
        });
        assert_eq!(out, [0, 10, 20, 30, 40]);
        assert_eq!(started.into_inner().unwrap(), [1, 3, 2, 0, 4]);
    }

    #[test]
    fn two_workers_run_every_item_once() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let runs = AtomicUsize::new(0);
        let items: Vec<u64> = (0..37).collect();
        let out = pool.install(|| {
            longest_first(
                &items,
                |&i| (i % 7) as f64,
                |&i| {
                    runs.fetch_add(1, Ordering::Relaxed);
                    i * i
                },
            )
        });
        assert_eq!(runs.into_inner(), 37);
        assert_eq!(out, items.iter().map(|i| i * i).collect::<Vec<_>>());
    }

    #[test]
    fn no_items_no_work() {
        let out: Vec<u8> = longest_first(&[] as &[u8], |_| 0.0, |&x| x);
        assert!(out.is_empty());
    }
}
