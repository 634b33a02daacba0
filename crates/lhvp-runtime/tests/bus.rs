//! The bus refuses what it did not make: a service created with other
//! settings, a second writer, a second executor; and its root is private.

use std::os::unix::fs::MetadataExt;

use iceoryx2::prelude::*;
use lhvp_msgs::OdometryMsg;
use lhvp_runtime::Bus;
use lhvp_runtime::bus::{config, root_dir};

fn prefix(tag: &str) -> String {
    format!("lhvp-t-bus-{tag}-{}", std::process::id())
}

#[test]
fn a_service_someone_else_created_with_other_settings_is_refused_by_name() {
    let p = prefix("qos");
    let bus = Bus::join(&p, "check").unwrap_or_else(|e| panic!("{e}"));
    let service = bus.services().odometry();
    // Created first, by a process that is not lhvp, in lhvp's root: more
    // writers allowed, and a reader that may block them.
    let cfg = config().unwrap_or_else(|e| panic!("{e}"));
    let node = NodeBuilder::new()
        .config(&cfg)
        .create::<ipc::Service>()
        .unwrap_or_else(|e| panic!("{e:?}"));
    let name: ServiceName = service
        .as_str()
        .try_into()
        .unwrap_or_else(|e| panic!("{e:?}"));
    for (publishers, overflow, what) in [(4, true, "max publishers 4"), (1, false, "incompatible")]
    {
        let _other = node
            .service_builder(&name)
            .publish_subscribe::<OdometryMsg>()
            .max_publishers(publishers)
            .max_subscribers(8)
            .max_nodes(16)
            .subscriber_max_buffer_size(64)
            .history_size(0)
            .enable_safe_overflow(overflow)
            .create()
            .unwrap_or_else(|e| panic!("{e:?}"));
        let err = bus
            .publisher::<OdometryMsg>(&service)
            .err()
            .unwrap_or_else(|| panic!("a foreign service ({what}) was used"))
            .to_string();
        assert!(err.contains(&service), "{err}");
        if overflow {
            assert!(err.contains(what) && err.contains("requires 1"), "{err}");
        } else {
            // iceoryx2 itself refuses a different overflow behaviour.
            assert!(err.to_lowercase().contains("overflow"), "{err}");
        }
    }
}

#[test]
fn one_writer_per_service_and_one_executor_per_prefix() {
    let p = prefix("one");
    let a = Bus::join(&p, "base").unwrap_or_else(|e| panic!("{e}"));
    let b = Bus::join(&p, "impostor").unwrap_or_else(|e| panic!("{e}"));
    let first = a
        .publisher::<OdometryMsg>(&a.services().odometry())
        .unwrap_or_else(|e| panic!("{e}"));
    let second = b.publisher::<OdometryMsg>(&b.services().odometry());
    assert!(second.is_err(), "a second writer joined");
    drop(first);
    // Once the first writer is gone, a new one may take its place.
    assert!(b.publisher::<OdometryMsg>(&b.services().odometry()).is_ok());

    let e1 = Bus::join(&p, "executor").unwrap_or_else(|e| panic!("{e}"));
    e1.refuse_if_alive("executor")
        .unwrap_or_else(|e| panic!("alone, yet refused: {e}"));
    let e2 = Bus::join(&p, "executor").unwrap_or_else(|e| panic!("{e}"));
    let why = e2
        .refuse_if_alive("executor")
        .err()
        .unwrap_or_else(|| panic!("a second executor was let in"))
        .to_string();
    assert!(
        why.contains(&format!("{p}:executor")) && why.contains("alive"),
        "{why}"
    );
}

#[test]
fn the_root_is_the_users_own_and_the_config_file_for_drivers_matches() {
    let _bus = Bus::join(&prefix("root"), "check").unwrap_or_else(|e| panic!("{e}"));
    let md = std::fs::metadata(root_dir()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(md.mode() & 0o777, 0o700, "root mode {:o}", md.mode());
    assert_eq!(md.uid(), rustix::process::getuid().as_raw());
    let text =
        std::fs::read_to_string(root_dir().join("iceoryx2.toml")).unwrap_or_else(|e| panic!("{e}"));
    let file: Config = toml::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(file, config().unwrap_or_else(|e| panic!("{e}")));
}

#[test]
fn namespaces_are_apart_and_a_bad_name_is_refused() {
    use lhvp_runtime::bus::{Namespace, config_in};
    let ns = Namespace::named(&format!("t{}-apart", std::process::id()))
        .unwrap_or_else(|e| panic!("{e}"));
    let p = prefix("ns");
    // A writer in the default namespace and one in `ns`, on the same
    // service name: both are let in, since they never meet.
    let a = Bus::join(&p, "base").unwrap_or_else(|e| panic!("{e}"));
    let b = Bus::join_in(&ns, &p, "base").unwrap_or_else(|e| panic!("{e}"));
    let _first = a
        .publisher::<OdometryMsg>(&a.services().odometry())
        .unwrap_or_else(|e| panic!("{e}"));
    let second = b.publisher::<OdometryMsg>(&b.services().odometry());
    assert!(second.is_ok(), "the namespaces share the service");
    // Neither sees the other's nodes.
    assert!(a.peers().iter().all(|n| n.id != b.id()));
    assert!(b.peers().iter().all(|n| n.id != a.id()));
    // Its own root, private like the default one, and its own file prefix.
    let root = ns.root_dir();
    assert_ne!(root, Namespace::default().root_dir());
    let md = std::fs::metadata(&root).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(md.mode() & 0o777, 0o700);
    let c = config_in(&ns).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        c.global.prefix.as_bytes(),
        ns.file_prefix().as_bytes(),
        "{:?}",
        c.global.prefix
    );
    assert!(ns.file_prefix() != Namespace::default().file_prefix());
    for bad in ["", "UPPER", "a/b", "../x", "x".repeat(25).as_str()] {
        let e = Namespace::named(bad).err().map(|e| e.to_string());
        assert!(
            e.as_ref()
                .is_some_and(|e| e.contains("LHVP_IPC_NAMESPACE") && e.contains("a-z 0-9 -")),
            "`{bad}`: {e:?}"
        );
    }
    drop(b);
    let _ = std::fs::remove_dir_all(&root);
}

/// A namespace knows its name; a service exists once someone opened it,
/// and asking does not create it.
#[test]
fn a_namespace_has_its_name_and_a_service_exists_once_opened() {
    use lhvp_runtime::bus::Namespace;
    let name = format!("t{}-svc", std::process::id());
    let ns = Namespace::named(&name).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(ns.name(), Some(name.as_str()));
    assert_eq!(Namespace::default().name(), None);
    let bus = Bus::join_in(&ns, &prefix("svc"), "check").unwrap_or_else(|e| panic!("{e}"));
    let service = bus.services().odometry();
    assert_eq!(bus.has_service(&service).ok(), Some(false));
    assert_eq!(
        bus.has_service(&service).ok(),
        Some(false),
        "asking created it"
    );
    let _p = bus
        .publisher::<OdometryMsg>(&service)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(bus.has_service(&service).ok(), Some(true));
    let _ = std::fs::remove_dir_all(ns.root_dir());
}

/// A role under a prefix is one process's at a time, taken before any
/// service: a second claim is refused naming the holder; another role, or
/// another prefix (a `/` in one is not another's `+`), is free; and the
/// role is free again once its holder lets go.
#[test]
fn a_role_on_a_prefix_is_claimed_once_and_freed_by_its_holder() {
    use lhvp_runtime::bus::{Namespace, claim_role_in};
    let ns = Namespace::named(&format!("t{}-claim", std::process::id()))
        .unwrap_or_else(|e| panic!("{e}"));
    let p = prefix("claim");
    let held = claim_role_in(&ns, &p, "executor").unwrap_or_else(|e| panic!("{e}"));
    let why = claim_role_in(&ns, &p, "executor")
        .err()
        .map(|e| e.to_string())
        .unwrap_or_else(|| panic!("claimed twice"));
    assert!(
        why.contains(&format!("process {} holds it", std::process::id()))
            && why.contains("one `executor` per prefix")
            && why.contains(&p),
        "{why}"
    );
    let arm = claim_role_in(&ns, &p, "arm").unwrap_or_else(|e| panic!("{e}"));
    let other = claim_role_in(&ns, &format!("{p}/x"), "executor").unwrap_or_else(|e| panic!("{e}"));
    let plus_free = claim_role_in(&ns, &format!("{p}-x"), "executor");
    assert!(plus_free.is_ok(), "{plus_free:?}");
    drop(held);
    let again = claim_role_in(&ns, &p, "executor");
    assert!(again.is_ok(), "{again:?}");
    drop((arm, other, plus_free, again));
    let _ = std::fs::remove_dir_all(ns.root_dir());
}
