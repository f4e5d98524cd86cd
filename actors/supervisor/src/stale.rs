//! What a killed actor leaves on the bus, and removing it before a restart.
//!
//! A SIGKILLed iceoryx2 node leaves its shared memory, its ports and its service tags
//! behind: iceoryx2's dead-node cleanup removes them ([`Cleaned::nodes`]).
//!
//! One state it does not repair: a node killed while it was *creating* a service. With
//! iceoryx2 0.10's file-based static storage a creator
//!
//! 1. writes a tag file `<node dir>/<node id>/<prefix><hash><service tag suffix>`,
//! 2. creates the service's static config `<service dir>/<prefix><hash><suffix>` with
//!    mode 0600 (owner read-write: "being set up"),
//! 3. writes and fsyncs the config, then sets the final mode (0400), then creates the
//!    dynamic config.
//!
//! Killed between 2 and the end of 3 (an fsync on a loaded disk: milliseconds), the file
//! stays at mode 0600 for good. Every later opener waits the creation timeout and fails
//! with `HangsInCreation`, and the dead-node cleanup treats the service as not existing
//! (it only removes the dead node's tag), so the restarted actor dies on the same error
//! forever: the cell's soak hit this on `hand/measured` in about one run of three.
//!
//! [`remove_abandoned_creations`] removes such a file when nobody can still be
//! creating it: the file is at mode 0600 *and* no node that is not known dead holds a
//! tag for its hash. A living creator wrote its tag before the file (step 1), and the
//! node list is read after the file is seen, so a creation in progress is never taken.
//! Only the cell's own services are looked at (their hashes come from the names in the
//! graph, for both the publish-subscribe and the event service of each name, and the
//! cell's heartbeat event service).

use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::{CallbackProgression, ServiceName, ipc};
use iceoryx2::service::Service;
use iceoryx2::service::messaging_pattern::MessagingPattern;
use iceoryx2::service::service_hash::ServiceHash;
use shared::cell_graph::CellGraph;
use std::collections::HashSet;
use std::fmt;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The mode iceoryx2's file-based static storage gives a static config while it is
/// being created (`INIT_PERMISSIONS`: owner read-write).
const BEING_CREATED_MODE: u32 = 0o600;

/// What [`Cleaned`]'s text says before the services it removed (for tools that count them
/// in a cell's output).
pub const ABANDONED_MARK: &str = "half-created service(s)";

/// What one cleaning removed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Cleaned {
    /// Dead nodes of the cell whose stale resources were removed.
    pub nodes: u64,
    /// Services of the cell (full names, `<cell>/<service>`) whose creation a dead node
    /// abandoned, removed so that they can be created again.
    pub abandoned_services: Vec<String>,
}

impl fmt::Display for Cleaned {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} dead iceoryx2 node(s) cleaned", self.nodes)?;
        if !self.abandoned_services.is_empty() {
            write!(f, ", {ABANDONED_MARK} {} removed", self.abandoned_services.join(", "))?;
        }
        Ok(())
    }
}

/// Remove the stale iceoryx2 resources of every dead node of `cell` (nodes are named
/// `<cell>.<actor>`), then the cell's services whose creation a dead node abandoned
/// ([`remove_abandoned_creations`]).
pub fn clean_stale_resources(cell: &CellGraph) -> Cleaned {
    let prefix = format!("{}.", cell.name);
    let mut nodes = 0;
    let _ = Node::<ipc::Service>::list(cell_bus::ports::iceoryx2_config(), |state| {
        if let NodeState::Dead(view) = state {
            let ours = view
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str().starts_with(&prefix));
            if ours && view.blocking_remove_stale_resources(Duration::from_millis(500)).is_ok() {
                nodes += 1;
            }
        }
        CallbackProgression::Continue
    });
    Cleaned {
        nodes,
        abandoned_services: remove_abandoned_creations(cell),
    }
}

/// One iceoryx2 service of the cell: its full name, its pattern and where its static
/// config and its creators' tags live.
#[derive(Debug, Clone)]
struct ServiceFiles {
    name: String,
    /// `<service dir>/<prefix><hash><static config suffix>`.
    static_config: PathBuf,
    /// `<prefix><hash><service tag suffix>`, the tag's file name in a node's directory.
    tag: String,
}

impl ServiceFiles {
    fn of(config: &Config, name: &str, pattern: MessagingPattern) -> Option<Self> {
        let service_name = ServiceName::new(name).ok()?;
        let hash = ServiceHash::new::<<ipc::Service as Service>::ServiceNameHasher>(&service_name, pattern);
        let g = &config.global;
        let file = |suffix: &dyn fmt::Display| format!("{}{}{suffix}", g.prefix, hash.as_str());
        Some(Self {
            name: name.to_string(),
            static_config: PathBuf::from(g.service_dir().to_string())
                .join(file(&g.service.static_config_storage_suffix)),
            tag: file(&g.node.service_tag_suffix),
        })
    }
}

/// Where iceoryx2 keeps the static config of the service named `full_name` (`<cell>/…`)
/// of `pattern`, on this host's global iceoryx2 config (for diagnostics and for tests that
/// make the state a killed creator leaves).
pub fn static_config_file(full_name: &str, pattern: MessagingPattern) -> Option<PathBuf> {
    ServiceFiles::of(cell_bus::ports::iceoryx2_config(), full_name, pattern).map(|s| s.static_config)
}

/// Make the state a creator killed mid-creation leaves, for fault-injection tests: the
/// static config of `full_name` (publish-subscribe) written and left at mode 0600. The
/// service directory is made by iceoryx2 itself first (a throwaway service is created and
/// dropped), as on a fresh host it does not exist yet. Returns the file.
pub fn make_half_created(full_name: &str) -> std::io::Result<PathBuf> {
    let io = |e: String| std::io::Error::other(format!("half-created {full_name}: {e}"));
    let node = iceoryx2::prelude::NodeBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| io(e.to_string()))?;
    let scratch =
        ServiceName::new(&format!("{full_name}.scratch{}", std::process::id())).map_err(|e| io(format!("{e:?}")))?;
    drop(
        node.service_builder(&scratch)
            .publish_subscribe::<u64>()
            .open_or_create()
            .map_err(|e| io(e.to_string()))?,
    );
    let file = static_config_file(full_name, MessagingPattern::PublishSubscribe)
        .ok_or_else(|| io("not a service name".into()))?;
    std::fs::write(&file, format!("service_name = \"{full_name}\"\n"))?;
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(BEING_CREATED_MODE))?;
    Ok(file)
}

/// Every service of `cell`, publish-subscribe and event, and its heartbeat event service.
fn cell_services(config: &Config, cell: &CellGraph) -> Vec<ServiceFiles> {
    cell.services
        .iter()
        .flat_map(|s| {
            let name = cell.service_name(&s.name);
            [MessagingPattern::PublishSubscribe, MessagingPattern::Event]
                .into_iter()
                .filter_map(move |p| ServiceFiles::of(config, &name, p))
        })
        .chain(ServiceFiles::of(
            config,
            &cell.heartbeat_service(),
            MessagingPattern::Event,
        ))
        .collect()
}

/// Whether the static config at `path` is still at the mode of a creation in progress.
fn being_created(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o777 == BEING_CREATED_MODE)
}

/// The directory names (decimal node ids) of every node that is not known to be dead:
/// alive, or of a state iceoryx2 cannot tell (inaccessible, undefined).
fn nodes_not_dead(config: &Config) -> HashSet<String> {
    let mut ids = HashSet::new();
    let _ = Node::<ipc::Service>::list(config, |state| {
        let id = match &state {
            NodeState::Alive(view) => Some(view.id().value()),
            NodeState::Dead(_) => None,
            NodeState::Inaccessible(id) | NodeState::Undefined(id) => Some(id.value()),
        };
        if let Some(id) = id {
            ids.insert(id.to_string());
        }
        CallbackProgression::Continue
    });
    ids
}

/// Whether a node of `not_dead` holds the tag `tag` in the node directory `node_dir`.
fn tagged_by_a_living_node(node_dir: &Path, not_dead: &HashSet<String>, tag: &str) -> bool {
    not_dead.iter().any(|id| node_dir.join(id).join(tag).exists())
}

/// Remove the static config of every service of `cell` that a dead node left half
/// created (see the module's documentation for the rule and why it is safe); returns
/// the services' full names.
pub fn remove_abandoned_creations(cell: &CellGraph) -> Vec<String> {
    let config = cell_bus::ports::iceoryx2_config();
    let candidates: Vec<ServiceFiles> = cell_services(config, cell)
        .into_iter()
        .filter(|s| being_created(&s.static_config))
        .collect();
    if candidates.is_empty() {
        return Vec::new();
    }
    // Read after the files were seen at mode 0600: a creator alive now is in this list.
    let not_dead = nodes_not_dead(config);
    let node_dir = PathBuf::from(config.global.node_dir().to_string());
    let mut removed = Vec::new();
    for s in candidates {
        if !tagged_by_a_living_node(&node_dir, &not_dead, &s.tag)
            && being_created(&s.static_config)
            && std::fs::remove_file(&s.static_config).is_ok()
        {
            removed.push(s.name);
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::NodeBuilder;
    use shared::cell_graph::{MessageType, ServiceDecl};

    fn cell(name: &str) -> CellGraph {
        CellGraph {
            name: name.into(),
            services: vec![ServiceDecl {
                name: "hand/measured".into(),
                ty: MessageType::MeasuredConfig,
            }],
            ..CellGraph::default()
        }
    }

    fn unique(tag: &str) -> String {
        format!("stale{}x{tag}", std::process::id())
    }

    fn open_or_create(node: &Node<ipc::Service>, name: &str) -> Result<(), String> {
        node.service_builder(&ServiceName::new(name).unwrap())
            .publish_subscribe::<u64>()
            .open_or_create()
            .map(drop)
            .map_err(|e| format!("{e:?}"))
    }

    /// The layout this module relies on is iceoryx2's: a service really created has its
    /// static config at the computed path, finalized (not 0600), and its creator's tag
    /// under the creator's node id. Nothing of a living, finished service is removed.
    #[test]
    fn the_computed_paths_are_where_iceoryx2_puts_a_service() {
        let graph = cell(&unique("paths"));
        let name = graph.service_name("hand/measured");
        let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
        let svc = node
            .service_builder(&ServiceName::new(&name).unwrap())
            .publish_subscribe::<u64>()
            .create()
            .unwrap();
        let config = cell_bus::ports::iceoryx2_config();
        let files = ServiceFiles::of(config, &name, MessagingPattern::PublishSubscribe).unwrap();
        assert!(files.static_config.is_file(), "{}", files.static_config.display());
        assert!(!being_created(&files.static_config));
        let node_dir = PathBuf::from(config.global.node_dir().to_string());
        let id = node.id().value().to_string();
        assert!(node_dir.join(&id).join(&files.tag).is_file(), "{}", files.tag);
        assert!(tagged_by_a_living_node(&node_dir, &nodes_not_dead(config), &files.tag));
        assert!(remove_abandoned_creations(&graph).is_empty());
        drop(svc);
    }

    /// A static config left at mode 0600 by a creator that died (the state the soak
    /// found: written, not yet made read-only) makes iceoryx2 itself refuse the service
    /// with `HangsInCreation`; after the cleaning it can be created again.
    #[test]
    fn a_creation_abandoned_by_a_dead_node_is_removed_and_the_service_opens_again() {
        let graph = cell(&unique("dead"));
        let name = graph.service_name("hand/measured");
        let file = make_half_created(&name).unwrap();
        let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
        let refused = open_or_create(&node, &name).unwrap_err();
        assert!(refused.contains("HangsInCreation"), "{refused}");

        assert_eq!(remove_abandoned_creations(&graph), vec![name.clone()]);
        assert!(!file.exists());
        open_or_create(&node, &name).unwrap();
        assert!(
            remove_abandoned_creations(&graph).is_empty(),
            "a finished service is kept"
        );
    }

    /// A half-created static config whose creator is alive (it holds its tag) is a
    /// creation in progress and is kept.
    #[test]
    fn a_creation_in_progress_is_kept() {
        let graph = cell(&unique("alive"));
        let name = graph.service_name("hand/measured");
        let config = cell_bus::ports::iceoryx2_config();
        let files = ServiceFiles::of(config, &name, MessagingPattern::PublishSubscribe).unwrap();
        let creator = NodeBuilder::new().create::<ipc::Service>().unwrap();
        make_half_created(&name).unwrap();
        let node_dir = PathBuf::from(config.global.node_dir().to_string());
        let tag = node_dir.join(creator.id().value().to_string()).join(&files.tag);
        std::fs::write(&tag, b"").unwrap();

        assert!(remove_abandoned_creations(&graph).is_empty());
        assert!(files.static_config.exists());

        std::fs::remove_file(&tag).unwrap();
        std::fs::remove_file(&files.static_config).unwrap();
    }

    #[test]
    fn the_cleaning_says_what_it_removed() {
        let mut c = Cleaned {
            nodes: 1,
            abandoned_services: vec![],
        };
        assert_eq!(c.to_string(), "1 dead iceoryx2 node(s) cleaned");
        c.abandoned_services.push("soak/hand/measured".into());
        assert_eq!(
            c.to_string(),
            "1 dead iceoryx2 node(s) cleaned, half-created service(s) soak/hand/measured removed"
        );
    }
}
