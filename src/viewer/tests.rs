use super::*;
use crate::genome::Shape;
use crate::plot::marks::{fly_and_show, show, Drone};
use crate::sim::drone::DroneState;
use crate::world::{ScenarioConfig, Weights};

fn world(resolution: usize) -> World {
    let cfg = ScenarioConfig {
        resolution,
        ..ScenarioConfig::default()
    };
    World::build(&cfg, true, Weights::default()).expect("the default world")
}

fn drones(n: usize) -> Vec<Chromosome> {
    crate::measure::random_population(Shape::new(6, 5).expect("a shape"), n, 3)
}

/// The JSON block of a page, parsed.
fn embedded(page: &str) -> serde_json::Value {
    let open = r#"<script type="application/json" id="flight-data">"#;
    let at = page.find(open).expect("the data block") + open.len();
    let end = at + page[at..].find("</script>").expect("its end");
    serde_json::from_str(&page[at..end]).expect("the data block is JSON")
}

#[test]
fn the_page_holds_one_trace_per_flight_with_every_state() {
    let world = world(257);
    let flights = show(
        &world,
        "fitness",
        drones(4)
            .iter()
            .enumerate()
            .map(|(i, c)| Drone {
                fitness: i as f64,
                states: trace_states(&world, c).1,
            })
            .collect(),
    );
    let page = flights_html(&world, &flights, "four drones").expect("a page");
    let data = embedded(&page);
    let shown = data["flights"].as_array().expect("flights");
    assert_eq!(shown.len(), flights.len());
    for (f, s) in flights.iter().zip(shown) {
        assert_eq!(s["label"], f.label.as_str());
        assert_eq!(s["number"], f.number);
        assert_eq!(s["end_symbol"]["symbol"], f.end_mark().shape.plotly());
        assert_eq!(s["end"], end_name(f.states.last().unwrap().end));
        let col = |name: &str| -> Vec<f64> {
            s[name]
                .as_array()
                .unwrap_or_else(|| panic!("column {name}"))
                .iter()
                .map(|v| v.as_f64().expect("a number"))
                .collect()
        };
        let each = |get: &dyn Fn(&DroneState) -> i32| -> Vec<f64> {
            f.states
                .iter()
                .map(|st| f64::from(get(st)) / 1000.0)
                .collect()
        };
        assert_eq!(col("x"), each(&|st| st.x));
        assert_eq!(col("y"), each(&|st| st.y));
        assert_eq!(col("z"), each(&|st| st.z));
        assert_eq!(col("power"), each(&|st| st.power));
        assert_eq!(col("integrity"), each(&|st| st.integrity));
        assert_eq!(
            col("above_ground"),
            each(&|st| st.z - world.ground(st.x, st.y))
        );
        let cycles: Vec<f64> = f.states.iter().map(|st| f64::from(st.cycles)).collect();
        assert_eq!(col("cycle"), cycles);
        assert_eq!(cycles[0], 0.0, "cycle 0 is the start");
    }
}

#[test]
fn the_terrain_is_decimated_to_160_a_side_with_its_edges() {
    let world = world(257);
    let t = terrain(&world);
    assert_eq!(t.grid, [257, 257]);
    assert_eq!((t.x.len(), t.y.len(), t.z.len()), (160, 160, 160));
    assert!(t.z.iter().all(|row| row.len() == 160));
    let p = &world.params;
    assert_eq!(t.x[0], 0.0);
    assert_eq!(*t.x.last().unwrap(), m(256 * p.cell_x));
    assert_eq!(*t.y.last().unwrap(), m(256 * p.cell_y));
    // The corner sample is the grid's corner, to 0.1 m.
    assert!((t.z[159][159] - m(world.heights[257 * 257 - 1])).abs() <= 0.05);
    let small = terrain(&self::world(65));
    assert_eq!(
        (small.x.len(), small.y.len()),
        (65, 65),
        "a small grid is kept whole"
    );
}

#[test]
fn the_page_opens_on_the_flights_start_and_target() {
    let world = world(257);
    let flights = fly_and_show(&world, "fitness", &drones(3));
    let data = page_data(&world, &flights, "framed");
    let f = data.frame;
    let inside = |q: [f64; 3]| {
        (f.x[0]..=f.x[1]).contains(&q[0])
            && (f.y[0]..=f.y[1]).contains(&q[1])
            && (f.z[0]..=f.z[1]).contains(&q[2])
    };
    assert!(inside(data.start) && inside(data.target.unwrap()), "{f:?}");
    for fl in &data.flights {
        for k in 0..fl.x.len() {
            assert!(inside([fl.x[k], fl.y[k], fl.z[k]]), "{f:?}");
        }
    }
    // The terrain drawn is the frame's, and the z axis spans it, not the domain's floor.
    let t = &data.terrain;
    assert!(t.x[0] <= f.x[0] + 1e-9 && *t.x.last().unwrap() >= f.x[1] - m(world.params.cell_x));
    assert!(t.z.iter().flatten().all(|v| (f.z[0]..=f.z[1]).contains(v)));
    assert!(f.z[0] > data.domain.floor, "{f:?} {:?}", data.domain.floor);
    assert!(
        data.overview.x.len() <= MAX_OVERVIEW_SIDE
            && *data.overview.x.last().unwrap() == data.domain.x
    );
    // The opening exaggeration is the frame's.
    let longer = (f.x[1] - f.x[0]).max(f.y[1] - f.y[0]);
    assert_eq!(
        data.exaggeration,
        opening_exaggeration((f.z[1] - f.z[0]) / longer).max(1.0)
    );
}

#[test]
fn run_flights_show_identical_paths_once() {
    let world = world(65);
    let c = drones(2);
    let flights = fly_and_show(
        &world,
        "fitness",
        &[c[0].clone(), c[0].clone(), c[1].clone()],
    );
    let distinct = usize::from(trace_states(&world, &c[0]).1 != trace_states(&world, &c[1]).1);
    assert_eq!(flights.len(), 1 + distinct);
    assert!(flights[0].label.ends_with(if distinct == 1 {
        "(also #2)"
    } else {
        "(also #2, #3)"
    }));
    assert_eq!(flights.last().unwrap().number, 3 - 2 * (1 - distinct));
}

#[test]
fn a_title_cannot_break_out_of_the_page() {
    let world = world(65);
    let flights = fly_and_show(&world, "fitness", &drones(1));
    let page = flights_html(&world, &flights, "</script><script>alert(1)</script>").unwrap();
    assert!(!page.contains("<script>alert"));
    assert_eq!(
        embedded(&page)["title"],
        "</script><script>alert(1)</script>"
    );
    assert_eq!(
        page.matches("</script>").count(),
        4,
        "the page's own four scripts"
    );
}

#[test]
fn the_opening_exaggeration_draws_the_height_at_a_third_of_the_side() {
    // The default `sar` domain: 235 m of height over 1024 m.
    assert_eq!(opening_exaggeration(235.0 / 1024.0), 1.5);
    assert_eq!(opening_exaggeration(0.35), 1.0);
    // A small map whose domain is three times taller than wide opens below true scale.
    assert_eq!(opening_exaggeration(3.0), 0.12);
    assert_eq!(opening_exaggeration(1e-6), 50.0);
    assert_eq!(opening_exaggeration(1e6), 0.02);
    let world = world(65);
    let data = page_data(&world, &[], "no flights");
    assert!(data.flights.is_empty() && data.target.is_some());
}
