//! The exports of finished jobs, rendered once and served from files.
//!
//! An export is a pure function of a finished job's stored plan and request, so the first
//! `GET` renders it (on the blocking pool, under an export slot) and writes it, atomically
//! (a temporary file renamed into place), into the cache's directory; every later `GET` or
//! `HEAD` streams that file, without reading the job from the store. Requests for the same
//! export of one job take turns ([`ExportCache::turn`]), so concurrent `GET`s wait for one
//! render rather than making many.
//!
//! The cache is bounded in bytes (`--export-cache-bytes`; each file counts at least one 4 KiB
//! block), the least recently used files going first; a file that would not fit, or that
//! would take the data dir's disk into its reserve (`--min-free-disk`), is served once from
//! memory and not kept. An entry leaves with its job: it is dropped once its job is past the
//! retention (the rule the store's sweep deletes by), checked on every lookup and swept each
//! retention interval.
//!
//! With the SQLite store the directory is `exports/` in the data dir, whose lock the server
//! holds, and it is emptied when the server starts (a new binary may render differently);
//! with PostgreSQL each replica keeps its own cache in a fresh temporary directory, removed
//! when it stops.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, Weak};
use std::time::Duration;

use tracing::warn;

use crate::jobs::{JobId, Scope};

/// What a file counts at least: one block of most file systems.
const MIN_CHARGE: u64 = 4096;

/// One export of one job: its route relative to the job (`plan.svg`, `uavs/3/mission.plan`).
#[derive(Clone, Debug, Hash, PartialEq, Eq)]
pub(crate) struct ExportKey {
    pub job: JobId,
    pub export: String,
}

/// What a kept export is served with.
#[derive(Clone, Debug)]
pub(crate) struct Headers {
    pub content_type: &'static str,
    pub disposition: String,
}

/// A lookup's answer.
pub(crate) enum Lookup {
    /// Kept: its file (open) with its length and headers.
    Hit {
        file: tokio::fs::File,
        len: u64,
        headers: Headers,
    },
    /// Kept, but the job is another client's: answered as missing.
    Foreign,
    Miss,
}

/// A kept file.
#[derive(Debug)]
struct Entry {
    path: PathBuf,
    len: u64,
    headers: Headers,
    client: String,
    finished_at: i64,
    /// Its place in the use order.
    used: u64,
}

impl Entry {
    fn charge(&self) -> u64 {
        self.len.max(MIN_CHARGE)
    }
}

#[derive(Default)]
struct Index {
    entries: HashMap<ExportKey, Entry>,
    /// Use order: the oldest use first.
    order: BTreeMap<u64, ExportKey>,
    clock: u64,
    bytes: u64,
    /// The turn of each export being looked for or rendered.
    turns: HashMap<ExportKey, Weak<tokio::sync::Mutex<()>>>,
}

impl Index {
    fn remove(&mut self, key: &ExportKey) -> Option<Entry> {
        let entry = self.entries.remove(key)?;
        self.order.remove(&entry.used);
        self.bytes -= entry.charge();
        Some(entry)
    }

    fn touch(&mut self, key: &ExportKey) {
        self.clock += 1;
        let clock = self.clock;
        if let Some(entry) = self.entries.get_mut(key) {
            self.order.remove(&entry.used);
            entry.used = clock;
            self.order.insert(clock, key.clone());
        }
    }
}

/// The cache of rendered exports: a directory and its index.
pub(crate) struct ExportCache {
    dir: PathBuf,
    /// The temporary directory of a shared store's replica, removed on drop.
    _temp: Option<tempfile::TempDir>,
    max_bytes: u64,
    min_free_disk: u64,
    retention: Option<Duration>,
    index: Mutex<Index>,
}

impl std::fmt::Debug for ExportCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExportCache")
            .field("dir", &self.dir)
            .field("max_bytes", &self.max_bytes)
            .finish_non_exhaustive()
    }
}

impl ExportCache {
    /// A cache in `data_dir/exports` (emptied first), or with `shared` in a fresh temporary
    /// directory; `max_bytes` 0 keeps nothing.
    ///
    /// # Errors
    /// When the directory cannot be emptied or made.
    pub(crate) fn open(
        data_dir: &Path,
        shared: bool,
        max_bytes: u64,
        min_free_disk: u64,
        retention: Option<Duration>,
    ) -> std::io::Result<ExportCache> {
        let (dir, temp) = if shared {
            let temp = tempfile::Builder::new()
                .prefix("gaswarm-exports-")
                .tempdir()?;
            (temp.path().to_owned(), Some(temp))
        } else {
            let dir = data_dir.join("exports");
            match std::fs::remove_dir_all(&dir) {
                Ok(()) => {}
                Err(err) if err.kind() == std::io::ErrorKind::NotFound => {}
                Err(err) => return Err(err),
            }
            std::fs::create_dir_all(&dir)?;
            (dir, None)
        };
        Ok(ExportCache {
            dir,
            _temp: temp,
            max_bytes,
            min_free_disk,
            retention,
            index: Mutex::new(Index::default()),
        })
    }

    /// The directory the files are kept in.
    #[cfg(test)]
    fn dir(&self) -> &Path {
        &self.dir
    }

    fn index(&self) -> std::sync::MutexGuard<'_, Index> {
        // The index stays consistent between statements: a panic elsewhere leaves it usable.
        self.index
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn expired(&self, finished_at: i64, now_ms: i64) -> bool {
        self.retention.is_some_and(|retention| {
            let retention = i64::try_from(retention.as_millis()).unwrap_or(i64::MAX);
            finished_at < now_ms.saturating_sub(retention)
        })
    }

    /// The kept export of `key`, when `scope` may see it and its job is within retention.
    pub(crate) async fn lookup(&self, key: &ExportKey, scope: &Scope, now_ms: i64) -> Lookup {
        let (path, len, headers) = {
            let mut index = self.index();
            let Some(entry) = index.entries.get(key) else {
                return Lookup::Miss;
            };
            if self.expired(entry.finished_at, now_ms) {
                if let Some(entry) = index.remove(key) {
                    let _ = std::fs::remove_file(entry.path);
                }
                return Lookup::Miss;
            }
            if !scope.sees(&entry.client) {
                return Lookup::Foreign;
            }
            let found = (entry.path.clone(), entry.len, entry.headers.clone());
            index.touch(key);
            found
        };
        // Evicted since (its file deleted): render it again.
        match tokio::fs::File::open(&path).await {
            Ok(file) => Lookup::Hit { file, len, headers },
            Err(_) => Lookup::Miss,
        }
    }

    /// Waits for the turn of `key`: one request at a time looks for it and renders it, so
    /// the others find it kept.
    pub(crate) async fn turn(&self, key: &ExportKey) -> tokio::sync::OwnedMutexGuard<()> {
        let turn = {
            let mut index = self.index();
            if index.turns.len() > 1024 {
                index.turns.retain(|_, turn| turn.strong_count() > 0);
            }
            match index.turns.get(key).and_then(Weak::upgrade) {
                Some(turn) => turn,
                None => {
                    let turn = Arc::new(tokio::sync::Mutex::new(()));
                    index.turns.insert(key.clone(), Arc::downgrade(&turn));
                    turn
                }
            }
        };
        turn.lock_owned().await
    }

    /// Keeps `body` as the export of `key` (a job of `client` that finished at
    /// `finished_at`) and returns its file, open at its start; `None` when it is not kept
    /// (too large for the cache, the disk near its reserve, or a write failed), and the
    /// caller serves `body` itself. Blocking: call it off the async threads.
    pub(crate) fn keep(
        &self,
        key: &ExportKey,
        client: &str,
        finished_at: i64,
        headers: Headers,
        body: &[u8],
    ) -> Option<std::fs::File> {
        let len = body.len() as u64;
        if len.max(MIN_CHARGE) > self.max_bytes {
            return None;
        }
        match fs4::available_space(&self.dir) {
            Ok(free) if free >= self.min_free_disk.saturating_add(len) => {}
            Ok(_) => return None,
            Err(err) => {
                warn!(dir = %self.dir.display(), %err, "export cache: cannot read the free space");
                return None;
            }
        }
        let written = (|| -> std::io::Result<(PathBuf, std::fs::File)> {
            let mut temp = tempfile::NamedTempFile::new_in(&self.dir)?;
            temp.write_all(body)?;
            let seq = {
                let mut index = self.index();
                index.clock += 1;
                index.clock
            };
            let path = self.dir.join(format!("{seq}.export"));
            let file = temp.persist(&path).map_err(|err| err.error)?;
            Ok((path, file))
        })();
        let (path, mut file) = match written {
            Ok(written) => written,
            Err(err) => {
                warn!(dir = %self.dir.display(), %err, "export cache: cannot write an export");
                return None;
            }
        };
        let mut evicted = Vec::new();
        {
            let mut index = self.index();
            if let Some(old) = index.remove(key) {
                evicted.push(old.path);
            }
            let charge = len.max(MIN_CHARGE);
            while index.bytes + charge > self.max_bytes {
                let Some((_, oldest)) = index.order.pop_first() else {
                    break;
                };
                if let Some(old) = index.entries.remove(&oldest) {
                    index.bytes -= old.charge();
                    evicted.push(old.path);
                }
            }
            index.clock += 1;
            let used = index.clock;
            index.order.insert(used, key.clone());
            index.bytes += charge;
            index.entries.insert(
                key.clone(),
                Entry {
                    path,
                    len,
                    headers,
                    client: client.to_owned(),
                    finished_at,
                    used,
                },
            );
        }
        for path in evicted {
            // A request streaming it keeps reading its open file.
            let _ = std::fs::remove_file(path);
        }
        use std::io::Seek;
        file.rewind().ok()?;
        Some(file)
    }

    /// Drops the exports of jobs past the retention. Blocking: call it off the async threads.
    pub(crate) fn expire(&self, now_ms: i64) -> usize {
        let gone: Vec<Entry> = {
            let mut index = self.index();
            let keys: Vec<ExportKey> = index
                .entries
                .iter()
                .filter(|(_, entry)| self.expired(entry.finished_at, now_ms))
                .map(|(key, _)| key.clone())
                .collect();
            keys.iter().filter_map(|key| index.remove(key)).collect()
        };
        for entry in &gone {
            let _ = std::fs::remove_file(&entry.path);
        }
        gone.len()
    }

    /// The bytes the kept files count, and how many there are.
    #[cfg(test)]
    fn usage(&self) -> (u64, usize) {
        let index = self.index();
        (index.bytes, index.entries.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(export: &str) -> ExportKey {
        ExportKey {
            job: JobId::new(),
            export: export.to_owned(),
        }
    }

    fn headers() -> Headers {
        Headers {
            content_type: "text/plain",
            disposition: "attachment".to_owned(),
        }
    }

    fn files(dir: &Path) -> usize {
        std::fs::read_dir(dir).unwrap().count()
    }

    #[tokio::test]
    async fn keeps_within_its_bytes_evicting_the_least_recently_used() {
        let data = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(data.path().join("exports")).unwrap();
        std::fs::write(data.path().join("exports/stale"), b"old").unwrap();
        let cache = ExportCache::open(data.path(), false, 3 * 8192, 0, None).unwrap();
        // Emptied at open.
        assert_eq!(files(cache.dir()), 0);
        let scope = Scope::Client("a".to_owned());
        let (one, two, three) = (key("one"), key("two"), key("three"));
        for k in [&one, &two, &three] {
            let body = vec![b'x'; 8000];
            let mut file = cache.keep(k, "a", 0, headers(), &body).unwrap();
            let mut read = Vec::new();
            std::io::Read::read_to_end(&mut file, &mut read).unwrap();
            assert_eq!(read, body);
        }
        assert_eq!(cache.usage(), (3 * 8000, 3));
        // Use `one`, so `two` is the least recently used.
        assert!(matches!(
            cache.lookup(&one, &scope, 0).await,
            Lookup::Hit { len: 8000, .. }
        ));
        cache.keep(&key("four"), "a", 0, headers(), &[b'y'; 8000]);
        assert!(matches!(cache.lookup(&two, &scope, 0).await, Lookup::Miss));
        assert!(matches!(
            cache.lookup(&one, &scope, 0).await,
            Lookup::Hit { .. }
        ));
        assert!(matches!(
            cache.lookup(&three, &scope, 0).await,
            Lookup::Hit { .. }
        ));
        assert_eq!(cache.usage(), (3 * 8000, 3));
        assert_eq!(files(cache.dir()), 3);
        // Too large for the whole cache: not kept.
        assert!(
            cache
                .keep(&key("big"), "a", 0, headers(), &[0; 30_000])
                .is_none()
        );
        // Small files count a block each.
        cache.keep(&key("tiny"), "a", 0, headers(), b"t");
        assert_eq!(cache.usage().1, 3);
        assert!(cache.usage().0 <= 3 * 8192);
        // Another client's export is answered as foreign; an admin sees it.
        let other = Scope::Client("b".to_owned());
        assert!(matches!(
            cache.lookup(&one, &other, 0).await,
            Lookup::Foreign
        ));
        assert!(matches!(
            cache.lookup(&one, &Scope::All, 0).await,
            Lookup::Hit { .. }
        ));
    }

    #[tokio::test]
    async fn an_export_leaves_with_its_job_and_nothing_is_kept_at_zero_bytes() {
        let data = tempfile::tempdir().unwrap();
        let day = Duration::from_secs(24 * 3600);
        let cache = ExportCache::open(data.path(), false, 1 << 20, 0, Some(day)).unwrap();
        let day_ms = 24 * 3600 * 1000;
        let (old, new) = (key("old"), key("new"));
        cache.keep(&old, "a", 1_000, headers(), b"old");
        cache.keep(&new, "a", 2 * day_ms, headers(), b"new");
        // At 1 day + 1 s + 1 ms, the first job is past the retention: gone at lookup.
        let now = day_ms + 1_001;
        assert!(matches!(
            cache.lookup(&old, &Scope::All, now).await,
            Lookup::Miss
        ));
        assert_eq!(cache.usage().1, 1);
        // The sweep drops the second a day after it finished.
        assert_eq!(cache.expire(2 * day_ms + day_ms - 1), 0);
        assert_eq!(cache.expire(3 * day_ms + 1), 1);
        assert_eq!(cache.usage(), (0, 0));
        assert_eq!(files(cache.dir()), 0);

        let off = ExportCache::open(data.path(), false, 0, 0, None).unwrap();
        assert!(off.keep(&new, "a", 0, headers(), b"x").is_none());
        // A disk whose free space is below the reserve keeps nothing.
        let full = ExportCache::open(data.path(), false, 1 << 20, u64::MAX / 2, None).unwrap();
        assert!(full.keep(&new, "a", 0, headers(), b"x").is_none());
    }

    #[tokio::test]
    async fn one_turn_at_a_time_per_export() {
        let data = tempfile::tempdir().unwrap();
        let cache = Arc::new(ExportCache::open(data.path(), false, 1 << 20, 0, None).unwrap());
        let k = key("plan.svg");
        let first = cache.turn(&k).await;
        let waiting = {
            let (cache, k) = (Arc::clone(&cache), k.clone());
            tokio::spawn(async move {
                let _turn = cache.turn(&k).await;
            })
        };
        // Another export's turn is free meanwhile.
        drop(cache.turn(&key("plan.kml")).await);
        tokio::time::sleep(Duration::from_millis(50)).await;
        assert!(!waiting.is_finished());
        drop(first);
        waiting.await.unwrap();
    }
}
