//! This user's iceoryx2 domain: the directory where the loop's iceoryx2
//! files live (its *root*) and the prefix of every file and shared-memory
//! name, so that two users never share a file or a segment name.
//!
//! iceoryx2's defaults are shared by everyone: `/tmp/iceoryx2/` is created
//! 0750 by whoever runs first (every other user's run then fails with
//! `InsufficientPermissions`), and its global management segment in
//! `/dev/shm` is 0666, so another user can truncate it, after which every
//! later node creation spins for good. Every process of the loop (plant-sim,
//! controller-node, the benchmarks, the tests, the stale-node listing)
//! therefore uses [`config`], never iceoryx2's global default nor a
//! `./config/iceoryx2.toml` found in the working directory.
//!
//! | setting | value |
//! |---|---|
//! | root | `$HINF_IOX2_ROOT` if set, else `$XDG_RUNTIME_DIR/hinf-iox2` when `XDG_RUNTIME_DIR` is a 0700 directory of ours, else `<temp dir>/hinf-iox2-<uid>` |
//! | prefix | `hinf_<uid>_<8 hex digits of FNV-1a of the root path>_` |
//! | config file | `<root>/iceoryx2.toml`, written (0600) by every process at start |
//!
//! The root must be a directory (not a symbolic link) owned by the effective
//! user with no group or other permission bits; it is created 0700 when it
//! is missing, and refused with a [`DomainError`] naming the path and the
//! condition otherwise. The hash of the root in the prefix makes a root
//! chosen by `HINF_IOX2_ROOT` a domain of its own, shared memory included.
//!
//! A foreign iceoryx2 0.10 client joins the loop's services by loading
//! `<root>/iceoryx2.toml` as its config (C: `iox2_config_from_file`, C++:
//! `iox2::Config::from_file`, Rust: `Config::from_file`; Python through the
//! same file) and giving it to its node builder, or by setting the two
//! values by hand: `global.root-path = "<root>/"` and `global.prefix =
//! "<prefix>"`. It must run as the same user (everything is owner-only) and
//! use the payload type names of [`crate`] (`hinf::wire::Measurement`, …).
//!
//! What iceoryx2 creates under a root of ours: its `nodes/` and `services/`
//! directories (0750 and 0755, iceoryx2's fixed modes; unreachable to others
//! through the 0700 root) and files 0600 or 0400; in `/dev/shm` segments
//! 0600, except the global management segment, which iceoryx2 makes 0666 and
//! [`Domain::guard_shared_memory`] sets to 0600 right after each node creation.

use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use iceoryx2::prelude::{Config, FileName, FilePath, Path as IoxPath, SemanticString};

/// The environment variable that selects the root (a foreign client's or a
/// test's own domain); validated like the default.
pub const ROOT_ENV: &str = "HINF_IOX2_ROOT";

/// The per-user runtime directory of the XDG base directory specification.
const XDG_RUNTIME_DIR_ENV: &str = "XDG_RUNTIME_DIR";

/// The root's name under `$XDG_RUNTIME_DIR`.
const XDG_ROOT_NAME: &str = "hinf-iox2";

/// The root's name under the temp dir, before the uid.
const TEMP_ROOT_STEM: &str = "hinf-iox2-";

/// The config file every process writes into the root.
pub const CONFIG_FILE: &str = "iceoryx2.toml";

/// Mode of the root: owner only.
const ROOT_MODE: u32 = 0o700;

/// Mode of the config file and of anything of ours in shared memory: owner read and write.
const OWNER_RW: u32 = 0o600;

/// Permission bits of group and others: none may be set on a root of ours.
const GROUP_OTHER_BITS: u32 = 0o077;

/// All permission bits of a mode (without the file type).
const PERMISSION_BITS: u32 = 0o7777;

/// Where glibc's `shm_open` puts POSIX shared memory.
pub const SHM_DIR: &str = "/dev/shm";

/// Suffix of iceoryx2's global management segment (its default `global.node.global-mgmt-suffix`).
const GLOBAL_MGMT_SUFFIX: &str = ".global_mgmt";

/// Mode of a segment iceoryx2 is still creating (owner write only until
/// initialised, iceoryx2-cal's `INIT_PERMISSIONS`): empty, but not truncated.
const IN_CREATION_MODE: u32 = 0o200;

/// FNV-1a, 32 bits: offset basis and prime (the published constants).
const FNV32_OFFSET: u32 = 0x811c_9dc5;
/// See [`FNV32_OFFSET`].
const FNV32_PRIME: u32 = 0x0100_0193;

/// A root or a shared-memory object that cannot be used, with what to change.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DomainError {
    /// `HINF_IOX2_ROOT` is not an absolute path.
    #[error(
        "{ROOT_ENV}={path:?} is not an absolute path: give the full path of a directory of yours"
    )]
    NotAbsolute {
        /// The value.
        path: String,
    },
    /// The root is a symbolic link (it could point anywhere, at any time).
    #[error(
        "iceoryx2 root {path} is a symbolic link: remove it, or set {ROOT_ENV} to a real directory of yours (mode 0700)"
    )]
    Symlink {
        /// The path.
        path: PathBuf,
    },
    /// The root exists and is not a directory.
    #[error(
        "iceoryx2 root {path} is not a directory: remove it, or set {ROOT_ENV} to a directory of yours"
    )]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
    /// The root, or a shared-memory object with our prefix, belongs to another user.
    #[error(
        "{path} is owned by uid {owner}, not by this user (uid {uid}): another user created it; remove it (as its owner or root) or set {ROOT_ENV} to a directory of yours"
    )]
    ForeignOwner {
        /// The path.
        path: PathBuf,
        /// Its owner.
        owner: u32,
        /// This process's effective uid.
        uid: u32,
    },
    /// The root can be entered, read or written by group or others.
    #[error(
        "iceoryx2 root {path} has mode {mode:04o}: group or others may use it; run `chmod 700 {path}` or set {ROOT_ENV} to a directory of mode 0700"
    )]
    OpenToOthers {
        /// The path.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// A shared-memory object with this user's prefix that is not a plain file of ours.
    #[error(
        "{path} carries this user's iceoryx2 prefix but is not a regular file: remove it (iceoryx2 would open it)"
    )]
    NotAFile {
        /// The path.
        path: PathBuf,
    },
    /// The root's path does not fit iceoryx2's path type (length, characters).
    #[error(
        "iceoryx2 root {path:?} cannot be an iceoryx2 path ({detail}): choose a shorter plain path with {ROOT_ENV}"
    )]
    Unrepresentable {
        /// The path.
        path: String,
        /// iceoryx2's complaint.
        detail: String,
    },
    /// Creating, inspecting or writing something failed.
    #[error("{what} {path}: {detail}")]
    Io {
        /// What was done.
        what: &'static str,
        /// The path.
        path: PathBuf,
        /// The OS error.
        detail: String,
    },
    /// iceoryx2's process-wide config was already another one.
    #[error(
        "iceoryx2's process-wide config was set before this domain ({detail}): set up the domain before anything else of iceoryx2"
    )]
    GlobalConfig {
        /// What went wrong.
        detail: String,
    },
}

fn io_err(what: &'static str, path: &Path, e: &std::io::Error) -> DomainError {
    DomainError::Io {
        what,
        path: path.to_path_buf(),
        detail: e.to_string(),
    }
}

/// This process's effective uid.
pub fn effective_uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// Where the root came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RootSource {
    /// `HINF_IOX2_ROOT`.
    Env,
    /// `$XDG_RUNTIME_DIR/hinf-iox2`.
    XdgRuntimeDir,
    /// `<temp dir>/hinf-iox2-<uid>`.
    TempDir,
}

/// A root of ours, its prefix and the iceoryx2 config that uses both.
#[derive(Clone, Debug)]
pub struct Domain {
    root: PathBuf,
    prefix: String,
    uid: u32,
    source: RootSource,
    config: Config,
}

/// What [`Domain::guard_shared_memory`] changed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShmRepairs {
    /// Segments of ours that were open to group or others, now 0600.
    pub tightened: usize,
    /// Truncated global management segments of ours, removed (iceoryx2
    /// would wait for them without limit; it creates a fresh one).
    pub removed: usize,
}

/// Check that `path` is a directory owned by `uid` with no group or other
/// permission bits, and not a symbolic link.
pub fn validate_root(path: &Path, uid: u32) -> Result<(), DomainError> {
    let meta = std::fs::symlink_metadata(path).map_err(|e| io_err("inspecting", path, &e))?;
    if meta.file_type().is_symlink() {
        return Err(DomainError::Symlink {
            path: path.to_path_buf(),
        });
    }
    if !meta.is_dir() {
        return Err(DomainError::NotADirectory {
            path: path.to_path_buf(),
        });
    }
    if meta.uid() != uid {
        return Err(DomainError::ForeignOwner {
            path: path.to_path_buf(),
            owner: meta.uid(),
            uid,
        });
    }
    let mode = meta.mode() & PERMISSION_BITS;
    if mode & GROUP_OTHER_BITS != 0 {
        return Err(DomainError::OpenToOthers {
            path: path.to_path_buf(),
            mode,
        });
    }
    Ok(())
}

/// Create `path` with mode 0700 if it is missing (its parent must exist),
/// then [`validate_root`] it.
pub fn prepare_root(path: &Path, uid: u32) -> Result<(), DomainError> {
    match std::fs::DirBuilder::new().mode(ROOT_MODE).create(path) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(io_err("creating the iceoryx2 root", path, &e)),
    }
    validate_root(path, uid)
}

/// The prefix of every name in the domain at `root` of user `uid`.
pub fn prefix_for(uid: u32, root: &Path) -> String {
    use std::os::unix::ffi::OsStrExt;
    let hash = root
        .as_os_str()
        .as_bytes()
        .iter()
        .fold(FNV32_OFFSET, |h, &b| {
            (h ^ u32::from(b)).wrapping_mul(FNV32_PRIME)
        });
    format!("hinf_{uid}_{hash:08x}_")
}

/// The default root of user `uid`: `$XDG_RUNTIME_DIR/hinf-iox2` when
/// `XDG_RUNTIME_DIR` is an absolute, valid root of ours itself (a 0700
/// directory we own), else `<temp dir>/hinf-iox2-<uid>`.
fn default_root(uid: u32) -> (PathBuf, RootSource) {
    if let Some(xdg) = std::env::var_os(XDG_RUNTIME_DIR_ENV).map(PathBuf::from)
        && xdg.is_absolute()
        && validate_root(&xdg, uid).is_ok()
    {
        return (xdg.join(XDG_ROOT_NAME), RootSource::XdgRuntimeDir);
    }
    (
        std::env::temp_dir().join(format!("{TEMP_ROOT_STEM}{uid}")),
        RootSource::TempDir,
    )
}

impl Domain {
    /// The domain at `root` for user `uid`: the root created or checked, the
    /// config built (nothing written, nothing of iceoryx2's global state touched).
    pub fn at(root: &Path, uid: u32, source: RootSource) -> Result<Domain, DomainError> {
        prepare_root(root, uid)?;
        let text = root.to_str().ok_or_else(|| DomainError::Unrepresentable {
            path: root.display().to_string(),
            detail: "not UTF-8".into(),
        })?;
        let unrepresentable = |detail: String| DomainError::Unrepresentable {
            path: text.to_string(),
            detail,
        };
        // iceoryx2 joins its entries onto the root: give it as a directory.
        let iox_root = IoxPath::new(format!("{}/", text.trim_end_matches('/')).as_bytes())
            .map_err(|e| unrepresentable(format!("{e:?}")))?;
        let prefix = prefix_for(uid, root);
        let mut config = Config::default();
        config.global.set_root_path(&iox_root);
        config.global.prefix = FileName::new(prefix.as_bytes())
            .map_err(|e| unrepresentable(format!("prefix: {e:?}")))?;
        Ok(Domain {
            root: root.to_path_buf(),
            prefix,
            uid,
            source,
            config,
        })
    }

    /// The domain this process's environment selects: `HINF_IOX2_ROOT`, else
    /// the default root of the effective user.
    pub fn from_env() -> Result<Domain, DomainError> {
        let uid = effective_uid();
        match std::env::var_os(ROOT_ENV).filter(|v| !v.is_empty()) {
            Some(v) => {
                let root = PathBuf::from(&v);
                if !root.is_absolute() {
                    return Err(DomainError::NotAbsolute {
                        path: v.to_string_lossy().into_owned(),
                    });
                }
                Domain::at(&root, uid, RootSource::Env)
            }
            None => {
                let (root, source) = default_root(uid);
                Domain::at(&root, uid, source)
            }
        }
    }

    /// The root directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The prefix of every file and shared-memory name.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The user it belongs to.
    pub fn uid(&self) -> u32 {
        self.uid
    }

    /// Where the root came from.
    pub fn source(&self) -> RootSource {
        self.source
    }

    /// The iceoryx2 config of the domain.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// `<root>/iceoryx2.toml`.
    pub fn config_file(&self) -> PathBuf {
        self.root.join(CONFIG_FILE)
    }

    /// Write the config to `<root>/iceoryx2.toml` (0600; written aside and
    /// renamed, so a concurrent reader never sees half a file) and return its path.
    pub fn write_config_file(&self) -> Result<PathBuf, DomainError> {
        use std::io::Write;
        let path = self.config_file();
        let text = toml::to_string(&self.config).map_err(|e| DomainError::Io {
            what: "serialising the iceoryx2 config for",
            path: path.clone(),
            detail: e.to_string(),
        })?;
        let aside = self
            .root
            .join(format!("{CONFIG_FILE}.{}.tmp", std::process::id()));
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .mode(OWNER_RW)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&aside)
            .map_err(|e| io_err("writing", &aside, &e))?;
        f.write_all(text.as_bytes())
            .map_err(|e| io_err("writing", &aside, &e))?;
        drop(f);
        std::fs::rename(&aside, &path).map_err(|e| io_err("renaming into", &path, &e))?;
        Ok(path)
    }

    /// Make the domain's config iceoryx2's process-wide one (what iceoryx2
    /// falls back to internally, e.g. for a dead node whose details cannot be
    /// read), through the config file: nothing reads `./config/iceoryx2.toml`.
    fn install(&self) -> Result<(), DomainError> {
        let path = self.write_config_file()?;
        let fp = FilePath::new(path.to_string_lossy().as_bytes()).map_err(|e| {
            DomainError::Unrepresentable {
                path: path.display().to_string(),
                detail: format!("{e:?}"),
            }
        })?;
        let global =
            Config::setup_global_config_from_file(&fp).map_err(|e| DomainError::GlobalConfig {
                detail: format!("loading {}: {e:?}", path.display()),
            })?;
        if *global != self.config {
            return Err(DomainError::GlobalConfig {
                detail: format!(
                    "it has root {} and prefix {}",
                    global.global.root_path(),
                    global.global.prefix
                ),
            });
        }
        Ok(())
    }

    /// Look at the domain's names in `shm_dir` ([`SHM_DIR`]): refuse one that
    /// another user owns or that is not a regular file (placed there to be
    /// opened by us), set ours that group or others may use to 0600, and
    /// remove a truncated global management segment of ours (iceoryx2 would
    /// wait for it to grow without limit). Called before and after each
    /// node creation.
    pub fn guard_shared_memory(&self, shm_dir: &Path) -> Result<ShmRepairs, DomainError> {
        let mut repairs = ShmRepairs::default();
        let entries = match std::fs::read_dir(shm_dir) {
            Ok(e) => e,
            // No shared-memory directory: nothing of anybody's to look at.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(repairs),
            Err(e) => return Err(io_err("listing", shm_dir, &e)),
        };
        for entry in entries {
            let entry = entry.map_err(|e| io_err("listing", shm_dir, &e))?;
            let name = entry.file_name();
            let Some(name) = name.to_str().filter(|n| n.starts_with(&self.prefix)) else {
                continue;
            };
            let path = entry.path();
            let meta = match std::fs::symlink_metadata(&path) {
                Ok(m) => m,
                // Removed since the listing (a node of ours cleaning up).
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(io_err("inspecting", &path, &e)),
            };
            if meta.uid() != self.uid {
                return Err(DomainError::ForeignOwner {
                    path,
                    owner: meta.uid(),
                    uid: self.uid,
                });
            }
            if !meta.file_type().is_file() {
                return Err(DomainError::NotAFile { path });
            }
            let mode = meta.mode() & PERMISSION_BITS;
            if name.ends_with(GLOBAL_MGMT_SUFFIX) && meta.len() == 0 && mode != IN_CREATION_MODE {
                match std::fs::remove_file(&path) {
                    Ok(()) => repairs.removed += 1,
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(io_err("removing the truncated", &path, &e)),
                }
            } else if mode & GROUP_OTHER_BITS != 0 {
                // Only the owner (us) can replace a file in the sticky /dev/shm.
                match std::fs::set_permissions(&path, std::fs::Permissions::from_mode(OWNER_RW)) {
                    Ok(()) => repairs.tightened += 1,
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(io_err("restricting", &path, &e)),
                }
            }
        }
        Ok(repairs)
    }
}

static DOMAIN: OnceLock<Result<Domain, DomainError>> = OnceLock::new();

/// This process's domain, set up once: the root created or checked, the
/// config file written and made iceoryx2's process-wide config. Call before
/// anything else of iceoryx2 (every function of [`crate::transport`] does).
pub fn domain() -> Result<&'static Domain, DomainError> {
    DOMAIN
        .get_or_init(|| {
            let d = Domain::from_env()?;
            d.install()?;
            Ok(d)
        })
        .as_ref()
        .map_err(Clone::clone)
}

/// This user's iceoryx2 config (see the module docs); every node of the loop uses it.
pub fn config() -> Result<&'static Config, DomainError> {
    domain().map(Domain::config)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The superuser's uid.
    const ROOT_UID: u32 = 0;
    /// The conventional uid and gid of `nobody`.
    const NOBODY: u32 = 65534;

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "hinf-domain-{tag}-{}-{:x}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.subsec_nanos())
        ));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_missing_root_is_created_owner_only_and_accepted() {
        let base = scratch("fresh");
        let root = base.join("root");
        let uid = effective_uid();
        let d = Domain::at(&root, uid, RootSource::Env).unwrap();
        let mode = std::fs::metadata(&root).unwrap().mode() & PERMISSION_BITS;
        assert_eq!(mode & GROUP_OTHER_BITS, 0, "{mode:o}");
        assert_eq!(
            d.config().global.root_path().to_string(),
            format!("{}/", root.display())
        );
        assert_eq!(d.config().global.prefix.to_string(), d.prefix());
        assert!(
            d.prefix().starts_with(&format!("hinf_{uid}_")),
            "{}",
            d.prefix()
        );
        std::fs::remove_dir_all(base).unwrap();
    }

    #[test]
    fn a_group_writable_root_is_refused_naming_path_and_mode() {
        let base = scratch("groupw");
        let root = base.join("root");
        std::fs::create_dir(&root).unwrap();
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o770)).unwrap();
        let e = Domain::at(&root, effective_uid(), RootSource::Env).unwrap_err();
        assert_eq!(
            e,
            DomainError::OpenToOthers {
                path: root.clone(),
                mode: 0o770
            }
        );
        let text = e.to_string();
        assert!(
            text.contains(&root.display().to_string()) && text.contains("0770"),
            "{text}"
        );
        // World-readable only is refused too.
        std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o704)).unwrap();
        assert!(matches!(
            validate_root(&root, effective_uid()),
            Err(DomainError::OpenToOthers { .. })
        ));
        std::fs::remove_dir_all(base).unwrap();
    }

    #[test]
    fn a_symlinked_root_is_refused_even_to_a_good_directory() {
        let base = scratch("symlink");
        let real = base.join("real");
        std::fs::DirBuilder::new()
            .mode(ROOT_MODE)
            .create(&real)
            .unwrap();
        let link = base.join("link");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        assert!(validate_root(&real, effective_uid()).is_ok());
        assert_eq!(
            Domain::at(&link, effective_uid(), RootSource::Env).unwrap_err(),
            DomainError::Symlink { path: link }
        );
        std::fs::remove_dir_all(base).unwrap();
    }

    #[test]
    fn a_root_of_another_user_is_refused() {
        let base = scratch("owner");
        let root = base.join("root");
        std::fs::DirBuilder::new()
            .mode(ROOT_MODE)
            .create(&root)
            .unwrap();
        if effective_uid() == ROOT_UID {
            // Root can give the directory away: a real foreign owner.
            let c = std::ffi::CString::new(root.to_str().unwrap()).unwrap();
            // SAFETY: chown on a path we created, with a valid C string.
            assert_eq!(unsafe { libc::chown(c.as_ptr(), NOBODY, NOBODY) }, 0);
            assert_eq!(
                Domain::at(&root, ROOT_UID, RootSource::Env).unwrap_err(),
                DomainError::ForeignOwner {
                    path: root.clone(),
                    owner: NOBODY,
                    uid: ROOT_UID
                }
            );
            std::fs::remove_dir_all(base).unwrap();
            return;
        }
        println!(
            "a_root_of_another_user_is_refused: not root, so the owner is checked against another uid"
        );
        let other = effective_uid().wrapping_add(1);
        assert_eq!(
            validate_root(&root, other).unwrap_err(),
            DomainError::ForeignOwner {
                path: root.clone(),
                owner: effective_uid(),
                uid: other
            }
        );
        std::fs::remove_dir_all(base).unwrap();
    }

    #[test]
    fn a_file_as_root_is_refused() {
        let base = scratch("file");
        let root = base.join("root");
        std::fs::write(&root, b"").unwrap();
        assert_eq!(
            Domain::at(&root, effective_uid(), RootSource::Env).unwrap_err(),
            DomainError::NotADirectory { path: root }
        );
        std::fs::remove_dir_all(base).unwrap();
    }

    #[test]
    fn prefixes_differ_by_user_and_by_root() {
        let a = Path::new("/tmp/hinf-iox2-0");
        let b = Path::new("/tmp/other");
        assert_ne!(prefix_for(0, a), prefix_for(1000, a));
        assert_ne!(prefix_for(0, a), prefix_for(0, b));
        assert_eq!(prefix_for(0, a), prefix_for(0, a));
        assert!(prefix_for(1000, a).starts_with("hinf_1000_"));
    }

    #[test]
    fn the_config_file_reads_back_as_the_same_config() {
        let base = scratch("config");
        let d = Domain::at(&base.join("root"), effective_uid(), RootSource::Env).unwrap();
        let path = d.write_config_file().unwrap();
        let mode = std::fs::metadata(&path).unwrap().mode() & PERMISSION_BITS;
        assert_eq!(mode, OWNER_RW);
        let back =
            Config::from_file(&FilePath::new(path.to_str().unwrap().as_bytes()).unwrap()).unwrap();
        assert_eq!(&back, d.config());
        std::fs::remove_dir_all(base).unwrap();
    }

    #[test]
    fn the_shared_memory_guard_tightens_repairs_and_refuses() {
        let base = scratch("shm");
        let d = Domain::at(&base.join("root"), effective_uid(), RootSource::Env).unwrap();
        let shm = base.join("shm");
        std::fs::create_dir(&shm).unwrap();
        let p = d.prefix();
        let write = |name: &str, bytes: &[u8], mode: u32| {
            let path = shm.join(name);
            std::fs::write(&path, bytes).unwrap();
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).unwrap();
            path
        };
        let open = write(&format!("{p}abc_node.0_10_0.global_mgmt"), &[0; 16], 0o666);
        let truncated = write(&format!("{p}xyz_other.global_mgmt"), b"", 0o600);
        let creating = write(&format!("{p}new_node.global_mgmt"), b"", IN_CREATION_MODE);
        let private = write(&format!("{p}svc.dynamic"), &[0; 8], 0o600);
        let foreign_prefix = write("iox2_abc_node.0_10_0.global_mgmt", &[0; 16], 0o666);
        let r = d.guard_shared_memory(&shm).unwrap();
        assert_eq!(
            r,
            ShmRepairs {
                tightened: 1,
                removed: 1
            }
        );
        let mode = |p: &Path| std::fs::metadata(p).unwrap().mode() & PERMISSION_BITS;
        assert_eq!(mode(&open), OWNER_RW);
        assert!(!truncated.exists());
        assert_eq!(
            mode(&creating),
            IN_CREATION_MODE,
            "a segment in creation is left alone"
        );
        assert_eq!(mode(&private), OWNER_RW);
        assert_eq!(
            mode(&foreign_prefix),
            0o666,
            "names of other domains are not ours"
        );
        // A link with our prefix is not a segment of ours.
        let link = shm.join(format!("{p}link"));
        std::os::unix::fs::symlink(&private, &link).unwrap();
        assert_eq!(
            d.guard_shared_memory(&shm).unwrap_err(),
            DomainError::NotAFile { path: link }
        );
        std::fs::remove_dir_all(base).unwrap();
    }
}
