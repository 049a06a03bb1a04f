//! A node's decision thread. A node's adapter receives on DDS callbacks and hands every input to
//! one thread that blocks on a channel and decides; the async side only waits for that thread's
//! result (or for shutdown). The thread is named (it shows in `top -H` and in panics) and a
//! panic on it becomes an error naming it, not a hang.

use std::future::Future;
use std::pin::Pin;
use std::task::{Context, Poll};
use tokio::sync::oneshot;

/// The thread ended without a result: it panicked.
#[derive(Debug, thiserror::Error)]
#[error("the {0} thread panicked")]
pub struct Panicked(pub &'static str);

/// A running worker thread; awaiting it gives what its work returned.
pub struct Worker<T> {
    name: &'static str,
    done: oneshot::Receiver<T>,
}

/// Run `work` on a thread of its own named `name`.
pub fn spawn_worker<T: Send + 'static>(
    name: &'static str,
    work: impl FnOnce() -> T + Send + 'static,
) -> std::io::Result<Worker<T>> {
    let (tx, done) = oneshot::channel();
    std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            // A panic drops `tx` unsent: the receiver sees the thread gone.
            let _ = tx.send(work());
        })?;
    Ok(Worker { name, done })
}

impl<T> Future for Worker<T> {
    type Output = Result<T, Panicked>;

    fn poll(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Self::Output> {
        let name = self.name;
        Pin::new(&mut self.done)
            .poll(cx)
            .map(|r| r.map_err(|_| Panicked(name)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_worker_gives_its_result_or_says_it_panicked() {
        let w = spawn_worker("adder", || 2 + 2).unwrap();
        assert_eq!(w.await.unwrap(), 4);
        let w = spawn_worker("doomed", || -> u8 { panic!("on purpose") }).unwrap();
        assert_eq!(
            w.await.unwrap_err().to_string(),
            "the doomed thread panicked"
        );
    }
}
